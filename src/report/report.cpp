// gnuplot runner, plain-text tables and the self-contained HTML report.
#include "quadmotion/report.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "quadmotion/error.hpp"

namespace quadmotion::report {
namespace {

namespace fs = std::filesystem;

// gnuplot single-quoted string: a quote is written twice.
std::string gp_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'')
      out += "''";
    else
      out += c;
  }
  return out + "'";
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs gnuplot on one script file; returns its stderr and exit status.
int run_gnuplot(const fs::path& script, std::string* err_text) {
  const fs::path err = script.string() + ".err";
  const std::string cmd =
      "gnuplot " + gp_quote(script.string()) + " 2>" + gp_quote(err.string()) + " >/dev/null";
  // gp_quote gives gnuplot quoting, which is also valid single-quote shell quoting only
  // for paths without quotes; the paths here are our own temporary files.
  const int rc = std::system(cmd.c_str());
  if (err_text) *err_text = read_file(err);
  std::error_code ec;
  fs::remove(err, ec);
  if (rc == -1) return -1;
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// Number of UTF-8 code points (display width for the text we produce).
size_t display_width(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s)
    if ((c & 0xc0) != 0x80) ++n;
  return n;
}

bool looks_numeric(const std::string& s) {
  if (s.empty()) return false;
  size_t digits = 0;
  for (char c : s) {
    if (c >= '0' && c <= '9')
      ++digits;
    else if (!(c == '.' || c == '-' || c == '+' || c == '%' || c == ',' || c == 'e' || c == 'x' || c == ' '))
      return false;
  }
  return digits > 0;
}

std::string escape_html(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

void gnuplot(const std::string& script, const fs::path& stem, int width, int height) {
  if (width < 16 || height < 16 || width > 20000 || height > 20000)
    throw InvalidArgument("report::gnuplot: figure size " + std::to_string(width) + "x" +
                          std::to_string(height) + " out of range 16..20000");
  static std::atomic<int> counter{0};
  const fs::path tmp = fs::temp_directory_path() / ("quadmotion-gp-" + std::to_string(::getpid()) + "-" +
                                                    std::to_string(counter++) + ".gp");
  if (!stem.parent_path().empty()) fs::create_directories(stem.parent_path());
  struct Output {
    const char* terminal;
    const char* ext;
  };
  const Output outputs[] = {
      {"svg dynamic enhanced font 'Helvetica,14' background rgb 'white'", ".svg"},
      {"pngcairo enhanced font 'Helvetica,12' background rgb 'white'", ".png"},
  };
  for (const auto& o : outputs) {
    const fs::path out = stem.string() + o.ext;
    {
      std::ofstream f(tmp);
      f << "set terminal " << o.terminal << " size " << width << "," << height << "\n";
      f << "set output " << gp_quote(out.string()) << "\n";
      f << script << "\n";
      f << "unset output\n";
      if (!f) throw Error("report::gnuplot: cannot write " + tmp.string());
    }
    std::string err;
    const int rc = run_gnuplot(tmp, &err);
    std::error_code ec;
    fs::remove(tmp, ec);
    if (rc != 0) {
      std::string first = err.substr(0, err.find_last_not_of(" \n\r") + 1);
      std::replace(first.begin(), first.end(), '\n', ' ');
      if (rc == 127 || first.find("not found") != std::string::npos)
        throw Error("gnuplot is not installed (Debian package gnuplot-nox); cannot draw " + out.string());
      throw Error("gnuplot failed drawing " + out.string() + ": " +
                  (first.empty() ? "exit " + std::to_string(rc) : first));
    }
    if (!fs::exists(out) || fs::file_size(out) == 0) throw Error("gnuplot wrote nothing to " + out.string());
  }
}

std::string Table::to_text() const {
  const size_t cols = std::max(
      header.size(),
      rows.empty() ? size_t{0} : std::max_element(rows.begin(), rows.end(), [](const auto& a, const auto& b) {
                                   return a.size() < b.size();
                                 })->size());
  std::vector<size_t> w(cols, 0);
  std::vector<bool> numeric(cols, true);
  auto cell = [](const std::vector<std::string>& r, size_t c) -> std::string {
    return c < r.size() ? r[c] : "";
  };
  for (size_t c = 0; c < cols; ++c) {
    w[c] = display_width(cell(header, c));
    bool any = false;
    for (const auto& r : rows) {
      w[c] = std::max(w[c], display_width(cell(r, c)));
      const std::string v = cell(r, c);
      if (!v.empty()) {
        any = true;
        if (!looks_numeric(v)) numeric[c] = false;
      }
    }
    if (!any || c == 0) numeric[c] = false;
  }
  std::string out;
  if (!title.empty()) out += title + "\n";
  auto line = [&](const std::vector<std::string>& r) {
    std::string s;
    for (size_t c = 0; c < cols; ++c) {
      const std::string v = cell(r, c);
      const std::string pad(w[c] - display_width(v), ' ');
      if (c) s += "  ";
      s += numeric[c] ? pad + v : v + (c + 1 < cols ? pad : "");
    }
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s + "\n";
  };
  if (!header.empty()) {
    out += line(header);
    size_t total = 0;
    for (size_t c = 0; c < cols; ++c) total += w[c] + (c ? 2 : 0);
    out += std::string(total, '-') + "\n";
  }
  for (const auto& r : rows) out += line(r);
  return out;
}

HtmlReport::HtmlReport(std::string title) : title_(std::move(title)) {}

void HtmlReport::add_heading(const std::string& text) {
  body_.push_back("<h2>" + escape_html(text) + "</h2>");
}

void HtmlReport::add_paragraph(const std::string& text) {
  body_.push_back("<p>" + escape_html(text) + "</p>");
}

void HtmlReport::add_table(const Table& table) {
  std::string s = "<table>";
  if (!table.title.empty()) s += "<caption>" + escape_html(table.title) + "</caption>";
  if (!table.header.empty()) {
    s += "<thead><tr>";
    for (const auto& h : table.header) s += "<th>" + escape_html(h) + "</th>";
    s += "</tr></thead>";
  }
  s += "<tbody>";
  for (const auto& r : table.rows) {
    s += "<tr>";
    for (const auto& c : r) s += "<td>" + escape_html(c) + "</td>";
    s += "</tr>";
  }
  s += "</tbody></table>";
  body_.push_back(s);
}

void HtmlReport::add_figure(const std::string& file, const std::string& caption) {
  body_.push_back("<figure><a href=\"" + escape_html(file) + "\"><img src=\"" + escape_html(file) +
                  "\" alt=\"" + escape_html(caption) + "\"></a><figcaption>" + escape_html(caption) +
                  "</figcaption></figure>");
}

void HtmlReport::write(const fs::path& path) const {
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + escape_html(title_) +
      "</title>\n<style>body{font-family:Helvetica,Arial,sans-serif;max-width:1100px;margin:2em "
      "auto;padding:0 1em;"
      "color:#222}table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #bbb;padding:3px 8px;"
      "text-align:right}th:first-child,td:first-child{text-align:left}caption{font-weight:bold;text-align:"
      "left;"
      "padding:4px 0}figure{margin:1.5em 0}img{max-width:100%;border:1px solid #ddd}figcaption{color:#555;"
      "font-size:90%}</style></head>\n<body>\n<h1>" +
      escape_html(title_) + "</h1>\n";
  for (const auto& b : body_) html += b + "\n";
  html += "</body></html>\n";
  if (!path.parent_path().empty()) fs::create_directories(path.parent_path());
  const fs::path tmp = path.string() + ".partial";
  {
    std::ofstream f(tmp, std::ios::binary);
    f << html;
    if (!f) throw Error("cannot write " + path.string());
  }
  fs::rename(tmp, path);
}

}  // namespace quadmotion::report
