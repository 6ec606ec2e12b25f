// PLACEHOLDER: replaced by the real implementation; every function throws until then.
#include "quadmotion/database.hpp"

#include "quadmotion/error.hpp"

namespace quadmotion {
#define QM_NI { throw Error("not implemented yet"); }
struct Database::Impl {};
Database::Database() = default;
Database::Database(Database&&) noexcept = default;
Database& Database::operator=(Database&&) noexcept = default;
Database::~Database() = default;
Database Database::create(const std::filesystem::path&, bool) QM_NI
Database Database::open(const std::filesystem::path&, bool) QM_NI
const std::filesystem::path& Database::path() const QM_NI
Database::Transaction::Transaction(Database& db) : db_(&db) { QM_NI }
Database::Transaction::~Transaction() = default;
void Database::Transaction::commit() QM_NI
int64_t Database::add_trial(const Motion&, const std::string&) QM_NI
void Database::update_trial_data(int64_t, const Motion&) QM_NI
void Database::remove_trial(int64_t) QM_NI
std::vector<TrialInfo> Database::trials() const QM_NI
TrialInfo Database::trial(int64_t) const QM_NI
std::optional<TrialInfo> Database::find_trial(const std::string&) const QM_NI
Motion Database::load(int64_t) const QM_NI
int64_t Database::total_frames() const QM_NI
void Database::add_annotations(const std::vector<Annotation>&) QM_NI
std::vector<Annotation> Database::annotations(int64_t, const std::string&) const QM_NI
std::vector<Annotation> Database::all_annotations(const std::string&) const QM_NI
void Database::remove_annotations(int64_t, const std::string&, const std::string&) QM_NI
void Database::set_meta(const std::string&, const std::string&) QM_NI
std::optional<std::string> Database::meta(const std::string&) const QM_NI
}  // namespace quadmotion
