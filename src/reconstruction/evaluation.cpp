// Stub (recon-solver): replaced by the figure-6 evaluation.
#include <stdexcept>

#include "quadmotion/reconstruction.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::reconstruction {

bool EvalOptions::IsValid(std::string* /*error*/) const {
  throw std::runtime_error("EvalOptions::IsValid: not implemented yet");
}
std::string EvalResult::to_json() const { throw std::runtime_error("EvalResult::to_json: not implemented yet"); }
std::vector<report::Table> EvalResult::tables() const {
  throw std::runtime_error("EvalResult::tables: not implemented yet");
}
double EvalResult::mean_error(const std::string&, const std::string&, double, double, double, double) const {
  throw std::runtime_error("EvalResult::mean_error: not implemented yet");
}
EvalResult evaluate(const Database& /*db*/, const Database* /*test*/, const EvalOptions& /*options*/,
                    Progress* /*progress*/) {
  throw std::runtime_error("reconstruction::evaluate: not implemented yet");
}
EvalResult run_demo_evaluation(const Database& /*db*/, const std::filesystem::path& /*dir*/,
                               const std::string& /*figure_prefix*/, report::HtmlReport& /*report*/,
                               const EvalOptions& /*options*/) {
  throw std::runtime_error("reconstruction::run_demo_evaluation: not implemented yet");
}

}  // namespace quadmotion::reconstruction
