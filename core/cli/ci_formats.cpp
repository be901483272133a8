#include "ci_formats.hpp"

#include "atomic_file.hpp"
#include "utf8.hpp"

#include <delaylab/errors.hpp>

#include <cstdio>
#include <sstream>

namespace delaylab::cli {

namespace fs = std::filesystem;

namespace {

// XML 1.0 text: the five special characters escaped, and the control
// characters XML cannot hold at all (a plugin's message may carry one) dropped.
std::string xml(const std::string& raw) {
  const std::string s = shown_bytes(raw);
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r') continue;
        out += c;
    }
  }
  return out;
}

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", s < 0 ? 0.0 : s);
  return buf;
}

// A table cell of Markdown: one line, its pipes escaped.
std::string md_cell(const std::string& raw) {
  std::string out;
  for (const char c : shown_bytes(raw)) {
    if (c == '|') out += "\\|";
    else if (c == '\n' || c == '\r') out += ' ';
    else out += c;
  }
  return out;
}

// A link target relative to a summary.md: spaces and parentheses would end it.
std::string md_link(const std::string& raw) {
  std::string out;
  for (const char c : shown_bytes(raw)) {
    if (c == ' ') out += "%20";
    else if (c == '(') out += "%28";
    else if (c == ')') out += "%29";
    else out += c;
  }
  return out;
}

std::string badge(const std::string& status) {
  if (status == "pass") return "✅";
  if (status == "deviation") return "⚠️";
  return "❌";
}

struct Tally {
  std::size_t tests = 0, failures = 0, errors = 0, skipped = 0;
};

std::string claim_text(const nlohmann::json& v) {
  return v.value("claim", std::string()).empty() ? v.value("name", std::string()) : v["claim"].get<std::string>();
}

std::string verdict_word(const nlohmann::json& v) {
  return v["pass"].get<bool>() ? "PASS" : v.contains("deviation") ? "DEVIATION" : "FAIL";
}

}  // namespace

std::string outcome_status(const RunOutcome& o, const std::string& error) {
  if (!error.empty()) return "error";
  if (o.failed_runs > 0) return "failed runs";
  bool deviation = false;
  for (const auto& v : o.expectations) {
    if (v["pass"].get<bool>()) continue;
    if (!v.contains("deviation")) return "fail";
    deviation = true;
  }
  return deviation ? "deviation" : "pass";
}

std::string junit_xml(const std::string& name, const std::vector<CiExperiment>& experiments) {
  Tally all;
  double all_seconds = 0;
  std::ostringstream body;
  for (const CiExperiment& e : experiments) {
    const RunOutcome& o = e.outcome;
    const std::string suite = o.name.empty() ? e.file.stem().string() : o.name;
    const std::string classname = "delaylab." + suite;
    const std::string report = (o.dir / "index.html").string();
    Tally t;
    std::ostringstream cases;
    if (!e.error.empty()) {
      // a refused file: one test case, an error (bad input), not a failure of the code under test
      ++t.tests, ++t.errors;
      cases << "    <testcase name=\"" << xml(suite) << ": experiment file\" classname=\"" << xml(classname)
            << "\" time=\"0.000\">\n      <error message=\"" << xml(e.error) << "\" type=\"bad input\">"
            << xml(e.file.string() + ": " + e.error) << "</error>\n    </testcase>\n";
    } else {
      // the runs: one test case an experiment, failed when a run failed
      ++t.tests;
      cases << "    <testcase name=\"" << xml(suite) << ": runs\" classname=\"" << xml(classname) << "\" time=\""
            << seconds_text(o.seconds) << "\">\n";
      if (o.failed_runs > 0) {
        ++t.failures;
        const std::string message = std::to_string(o.failed_runs) + " of " + std::to_string(o.runs) + " run(s) failed";
        cases << "      <failure message=\"" << xml(message) << "\" type=\"failed runs\">"
              << xml(message + "; the first: " + o.first_failure + "\nreport: " + report) << "</failure>\n";
      }
      cases << "    </testcase>\n";
      for (const auto& v : o.expectations) {
        ++t.tests;
        const std::string claim = claim_text(v), detail = v.value("detail", std::string());
        cases << "    <testcase name=\"" << xml(v.value("name", std::string())) << "\" classname=\""
              << xml(classname) << "\" time=\"0.000\">\n";
        const std::string text = claim + "\nmeasured: " + detail + "\ndeclared at: " + v.value("at", std::string()) +
                                 "\nreport: " + report;
        if (!v["pass"].get<bool>() && v.contains("deviation")) {
          // a documented deviation does not fail the run: reported, not failed
          ++t.skipped;
          cases << "      <skipped message=\"" << xml("documented deviation: " + v["deviation"].get<std::string>())
                << "\"/>\n      <system-out>" << xml(text) << "</system-out>\n";
        } else if (!v["pass"].get<bool>()) {
          ++t.failures;
          cases << "      <failure message=\"" << xml(claim + ": " + detail) << "\" type=\"claim\">" << xml(text)
                << "</failure>\n";
        }
        cases << "    </testcase>\n";
      }
    }
    body << "  <testsuite name=\"" << xml(suite) << "\" tests=\"" << t.tests << "\" failures=\"" << t.failures
         << "\" errors=\"" << t.errors << "\" skipped=\"" << t.skipped << "\" time=\"" << seconds_text(o.seconds)
         << "\">\n    <properties>\n      <property name=\"experiment_file\" value=\"" << xml(e.file.string())
         << "\"/>\n      <property name=\"report\" value=\"" << xml(e.error.empty() ? report : std::string()) << "\"/>\n"
         << "    </properties>\n"
         << cases.str() << "  </testsuite>\n";
    all.tests += t.tests, all.failures += t.failures, all.errors += t.errors, all.skipped += t.skipped;
    all_seconds += o.seconds;
  }
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"" << xml(name) << "\" tests=\"" << all.tests
    << "\" failures=\"" << all.failures << "\" errors=\"" << all.errors << "\" skipped=\"" << all.skipped
    << "\" time=\"" << seconds_text(all_seconds) << "\">\n"
    << body.str() << "</testsuites>\n";
  return x.str();
}

void check_junit_file(const fs::path& file) {
  if (file.empty()) return;
  std::error_code ec;
  if (fs::is_directory(file, ec))
    throw ConfigError("--junit " + shown_bytes(file.string()) + ": is a folder; name the XML file to write, e.g. --junit " +
                      shown_bytes((file / "junit.xml").string()));
  const fs::path parent = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  if (!fs::is_directory(parent, ec))
    throw ConfigError("--junit " + shown_bytes(file.string()) + ": the folder " + shown_bytes(parent.string()) +
                      " does not exist; create it first, or name a file in an existing folder (nothing was run)");
}

void write_junit(const fs::path& file, const std::string& xml_text) {
  if (!file.empty()) write_file_atomically(file, xml_text);
}

std::string run_summary_markdown(const CiExperiment& e) {
  const RunOutcome& o = e.outcome;
  const std::string status = outcome_status(o, e.error);
  std::ostringstream m;
  m << "### " << badge(status) << " " << md_cell(o.name) << ": " << status << "\n\n";
  if (!o.figure.empty() || !o.caption.empty())
    m << "*" << md_cell(o.figure) << (o.figure.empty() || o.caption.empty() ? "" : ": ") << md_cell(o.caption)
      << "*\n\n";
  m << o.runs << " run(s)";
  if (o.failed_runs > 0) m << ", **" << o.failed_runs << " failed**; the first: " << md_cell(o.first_failure);
  m << ".\n\n";  // no timings: the file is the same for the same results, like the tables
  for (const std::string& line : o.boundary_lines) m << "- " << md_cell(line) << '\n';
  if (!o.boundary_lines.empty()) m << '\n';
  if (!o.expectations.empty()) {
    std::size_t pass = 0;
    for (const auto& v : o.expectations) pass += v["pass"].get<bool>();
    m << pass << " of " << o.expectations.size() << " claim(s) hold.\n\n| verdict | claim | measured |\n|---|---|---|\n";
    for (const auto& v : o.expectations)
      m << "| " << verdict_word(v) << " | **" << md_cell(v.value("name", std::string())) << "**: "
        << md_cell(claim_text(v)) << " | " << md_cell(v.value("detail", std::string()))
        << (v.contains("deviation") && !v["pass"].get<bool>() ? " (documented deviation: " + md_cell(v["deviation"].get<std::string>()) + ")"
                                                              : std::string())
        << " |\n";
    m << '\n';
  }
  for (const std::string& png : o.pngs) m << "![" << md_cell(png) << "](" << md_link(png) << ")\n";
  if (!o.pngs.empty()) m << '\n';
  m << "Full report: [index.html](index.html); data: [summary.json](summary.json), [cells.csv](cells.csv).\n";
  return m.str();
}

std::string suite_summary_markdown(const std::string& title, const std::vector<CiExperiment>& experiments) {
  std::size_t passing = 0;
  for (const CiExperiment& e : experiments) {
    const std::string s = outcome_status(e.outcome, e.error);
    passing += s == "pass" || s == "deviation";
  }
  std::ostringstream m;
  m << "## " << (passing == experiments.size() ? "✅ " : "❌ ") << md_cell(title) << ": " << passing << " of "
    << experiments.size() << " experiment(s) pass\n\n| | experiment | status | claims |\n|---|---|---|---|\n";
  for (const CiExperiment& e : experiments) {
    const std::string stem = e.file.stem().string(), status = outcome_status(e.outcome, e.error);
    std::size_t pass = 0;
    for (const auto& v : e.outcome.expectations) pass += v["pass"].get<bool>();
    m << "| " << badge(status) << " | " << (e.error.empty() ? "[" + md_cell(stem) + "](" + md_link(stem) + "/index.html)" : md_cell(stem))
      << " | " << status << " | " << pass << "/" << e.outcome.expectations.size() << " |\n";
  }
  m << '\n';
  for (const CiExperiment& e : experiments) {
    const std::string stem = e.file.stem().string();
    if (!e.error.empty()) m << "- **" << md_cell(stem) << "** was refused: " << md_cell(e.error) << '\n';
    if (e.outcome.failed_runs > 0)
      m << "- **" << md_cell(stem) << "**: " << e.outcome.failed_runs << " of " << e.outcome.runs
        << " run(s) failed; the first: " << md_cell(e.outcome.first_failure) << '\n';
    for (const auto& v : e.outcome.expectations)
      if (!v["pass"].get<bool>())
        m << "- **" << md_cell(stem) << "** " << verdict_word(v) << " " << md_cell(v.value("name", std::string()))
          << ": " << md_cell(claim_text(v)) << " — " << md_cell(v.value("detail", std::string())) << '\n';
  }
  m << "\n### Key figures\n\n";
  for (const CiExperiment& e : experiments)
    if (!e.outcome.pngs.empty()) {
      const std::string stem = e.file.stem().string();
      m << "**" << md_cell(e.outcome.figure.empty() ? stem : e.outcome.figure) << "**\n\n![" << md_cell(stem) << "]("
        << md_link(stem + "/" + e.outcome.pngs.front()) << ")\n\n";
    }
  m << "Front page: [index.html](index.html).\n";
  return m.str();
}

}  // namespace delaylab::cli
