// `delaylab suite FOLDER`: every experiment file of a folder (hidden ones
// skipped), in file-name order, each into OUT/<file stem>/, then
// OUT/index.html: a front page with each figure's caption, status, plots and
// claims, and links to its own report and experiment file. OUT is one
// generation (output_generation.hpp): an experiment that is refused leaves no
// folder in it, and a stopped suite leaves the previous OUT as it was.
// Exit code: the worst of the experiments' (2 bad input, 1 failed runs, 3
// failed claims).
#include "ci_formats.hpp"
#include "common.hpp"
#include "interrupt.hpp"

#include "atomic_file.hpp"
#include "human.hpp"
#include "output_generation.hpp"
#include "report_library.hpp"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>

namespace delaylab::cli {

namespace {

std::string esc(const std::string& s) { return report_library().html_escape(s); }

struct Entry {
  std::filesystem::path file;
  RunOutcome outcome;
  std::string error;  // bad input
  double seconds = 0;
};

std::string status_of(const Entry& e) { return outcome_status(e.outcome, e.error); }

int severity(int code) { return code == exit_bad_input ? 3 : code == exit_run_failed ? 2 : code == exit_expectation_failed ? 1 : 0; }

}  // namespace

int command_suite(const std::filesystem::path& folder, const RunOptions& opt, const CommonOptions& common) {
  if (!std::filesystem::is_directory(folder)) throw ConfigError(folder.string() + ": not a folder of experiment files");
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(folder))
    if (e.path().extension() == ".toml" && e.path().filename().string().front() != '.') files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw ConfigError(folder.string() + ": no *.toml experiment files");
  // Each experiment's outputs go to OUT/<stem>/ beside the suite's own files:
  // a stem that is no folder name, or is the name of one of those, is
  // refused before anything runs, not after every run when its folder and
  // the front page collide.
  for (const auto& f : files) {
    const std::string stem = f.stem().string();
    std::string why = output_name_problem(stem);
    if (why.empty() && (stem == "index.html" || stem == "summary.md" || stem == output_marker))
      why = "it is the name of the suite's own " + stem + " in the output folder";
    if (!why.empty())
      throw ConfigError(f.string() + ": its outputs would go to the folder '" + stem + "' of the suite's output, and " +
                        why + "; rename the file (nothing was run)");
  }
  const std::string suite_name = std::filesystem::canonical(folder).filename().string();  // also of "dir/"
  const std::filesystem::path out = opt.out.empty() ? std::filesystem::path("out") / suite_name : opt.out;
  const PluginRegistry reg = load_registry(common);
  check_junit_file(opt.junit);
  OutputGeneration generation(out, "suite " + suite_name);

  std::vector<Entry> entries;
  int worst = exit_ok;
  const auto t_all = std::chrono::steady_clock::now();
  for (const auto& f : files) {
    throw_if_interrupted();
    Entry e;
    e.file = f;
    RunOptions ro = opt;
    ro.file = f;
    ro.quiet = true;
    const std::filesystem::path dir = generation.staging() / f.stem();
    const auto t0 = std::chrono::steady_clock::now();
    try {
      e.outcome = run_experiment(ro, reg, &dir);
      e.outcome.dir = out / f.stem();
      std::filesystem::copy_file(f, dir / f.filename(), std::filesystem::copy_options::overwrite_existing);
    } catch (const Error& err) {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);  // nothing half-written of a refused experiment
      e.error = err.what();
      e.outcome.exit_code = exit_bad_input;
      std::cerr << "delaylab: error: " << err.what() << '\n';
    }
    e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    e.outcome.seconds = e.seconds;
    if (severity(e.outcome.exit_code) > severity(worst)) worst = e.outcome.exit_code;
    if (!opt.quiet) {
      std::printf("  %-34s %-12s %8s", f.stem().string().c_str(), status_of(e).c_str(), format_duration(e.seconds).c_str());
      std::size_t pass = 0;
      for (const auto& v : e.outcome.expectations) pass += v["pass"].get<bool>();
      std::printf("  %zu/%zu claims hold\n", pass, e.outcome.expectations.size());
      for (const std::string& line : e.outcome.boundary_lines) std::printf("      %s\n", line.c_str());
      for (const auto& v : e.outcome.expectations)
        if (!v["pass"].get<bool>())
          std::printf("      %s %s: %s\n", v.contains("deviation") ? "DEVIATION" : "FAIL",
                      v["name"].get<std::string>().c_str(), v["detail"].get<std::string>().c_str());
    }
    entries.push_back(std::move(e));
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();

  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << esc(folder.filename().string())
    << " — delaylab</title>\n<style>body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1250px;"
       "margin:2em auto;padding:0 1em;color:#222}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
       "padding:.3em .6em;text-align:left;vertical-align:top}th{background:#f3f3f3}.pass{color:#0a6b2e;font-weight:"
       "bold}.fail,.error,.failed{color:#b00020;font-weight:bold}.deviation{color:#a05a00;font-weight:bold}img{"
       "max-width:100%;border:1px solid #ddd}section{margin-top:2.5em;border-top:2px solid #bbb}blockquote{"
       "font-style:italic;color:#444}.n{white-space:nowrap}"
       // a table wider than the page scrolls within itself, its first column held (as in a run's index.html)
       ".wide{overflow-x:auto;max-width:100%;margin:.5em 0}.wide td:first-child,.wide th:first-child{position:"
       "sticky;left:0;background:#fff;z-index:1}.wide th:first-child{background:#f3f3f3}</style></head><body>\n";
  h << "<h1>" << esc(opt.title.empty() ? folder.filename().string() + ", regenerated by delaylab" : opt.title)
    << "</h1>\n"
    << "<p>" << entries.size() << " experiments from <code>" << esc(folder.string()) << "</code>"
    << (opt.reduced ? " in <b>reduced mode</b> (fewer samples and replicates)" : "") << ", "
    << format_duration(total) << " in all. Each figure below shows its caption, our plots, and the claims checked "
       "against our measurements. A <span class=deviation>deviation</span> is a claim that a faithful reading does not "
       "reproduce; it is shown with the numbers, not tuned away.</p>\n";
  h << "<div class=wide><table><tr><th>figure</th><th>experiment</th><th>status</th><th>claims</th><th>time</th></tr>\n";
  for (const auto& e : entries) {
    const std::string stem = e.file.stem().string(), st = status_of(e);
    std::size_t pass = 0;
    for (const auto& v : e.outcome.expectations) pass += v["pass"].get<bool>();
    const std::string t = format_duration(e.seconds);
    h << "<tr><td><a href=\"#" << esc(stem) << "\">" << esc(e.outcome.figure.empty() ? stem : e.outcome.figure)
      << "</a></td><td>" << esc(stem) << "</td><td class=\"" << st.substr(0, st.find(' ')) << "\">" << st
      << "</td><td>" << pass << "/" << e.outcome.expectations.size() << "</td><td>" << t << "</td></tr>\n";
  }
  h << "</table></div>\n";
  for (const auto& e : entries) {
    const std::string stem = e.file.stem().string(), st = status_of(e);
    h << "<section id=\"" << esc(stem) << "\"><h2>" << esc(e.outcome.figure.empty() ? stem : e.outcome.figure)
      << " <small>(" << esc(stem) << ", <span class=\"" << st.substr(0, st.find(' ')) << "\">" << st << "</span>)</small></h2>\n";
    if (!e.outcome.caption.empty()) h << "<blockquote>" << esc(e.outcome.caption) << "</blockquote>\n";
    if (!e.error.empty()) {
      h << "<p class=error>" << esc(e.error) << "</p></section>\n";
      continue;
    }
    for (const auto& p : e.outcome.pngs) h << "<p><img src=\"" << esc(stem + "/" + p) << "\" alt=\"" << esc(p) << "\"></p>\n";
    if (!e.outcome.expectations.empty()) {
      h << "<div class=wide><table><tr><th>claim</th><th>verdict</th><th>measured</th></tr>\n";
      for (const auto& v : e.outcome.expectations) {
        const bool dev = v.contains("deviation"), ok = v["pass"].get<bool>();
        const std::string cls = ok ? "pass" : dev ? "deviation" : "fail";
        h << "<tr><td><b>" << esc(v["name"].get<std::string>()) << "</b><br>" << esc(v["claim"].get<std::string>())
          << "</td><td class=" << cls << ">" << (ok ? "PASS" : dev ? "DEVIATION" : "FAIL") << "</td><td>"
          << report_library().html_numbers(v["detail"].get<std::string>());
        if (dev) h << "<br><i>" << esc(v["deviation"].get<std::string>()) << "</i>";
        h << "</td></tr>\n";
      }
      h << "</table></div>\n";
    }
    h << "<p>Full report: <a href=\"" << esc(stem) << "/index.html\">" << esc(stem) << "/index.html</a>; experiment file: <a href=\""
      << esc(stem + "/" + e.file.filename().string()) << "\">" << esc(e.file.filename().string()) << "</a></p></section>\n";
  }
  h << "</body></html>\n";
  write_file_atomically(generation.staging() / "index.html", h.str());
  std::vector<CiExperiment> ci;
  for (const auto& e : entries) ci.push_back({e.outcome, e.error, e.file});
  const std::string title = opt.title.empty() ? suite_name : opt.title;
  write_file_atomically(generation.staging() / "summary.md", suite_summary_markdown(title, ci));
  throw_if_interrupted();
  generation.commit();
  outputs_committed();
  write_junit(opt.junit, junit_xml("delaylab suite " + title, ci));
  if (!opt.quiet)
    std::printf("suite: %zu experiments in %s -> %s\n", entries.size(), format_duration(total).c_str(),
                (out / "index.html").c_str());
  return worst;
}

}  // namespace delaylab::cli
