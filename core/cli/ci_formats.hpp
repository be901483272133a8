// What a CI system reads besides the exit code (issue 28 §2): a JUnit XML
// file (`run` and `suite` with --junit FILE) and summary.md beside each
// index.html, a short Markdown page that a job can append to its summary
// as it is (`cat out/NAME/summary.md >> "$GITHUB_STEP_SUMMARY"`).
//
// JUnit, in the structure the common schema (the one Jenkins, GitLab and
// GitHub's test reporters read) gives it:
//   <testsuites name tests failures errors skipped time>
//     <testsuite name tests failures errors skipped time>   one per experiment
//       <properties>: experiment_file, report (the index.html)
//       <testcase name classname time>                      one per claim, and "runs"
//         <failure message type>TEXT</failure>              a claim that failed, or failed runs
//         <skipped message/>                                a documented deviation
//         <error message type>TEXT</error>                  an experiment that was refused
// A failure's text holds the claim, its numbers, where it is declared and
// the report's path.
#pragma once

#include "commands.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace delaylab::cli {

// One experiment as CI sees it: what it produced, or why it was refused.
struct CiExperiment {
  RunOutcome outcome;
  std::string error;                // bad input: the message (exit 2)
  std::filesystem::path file;       // the experiment file
};

// pass: every claim holds; deviation: only documented deviations fail;
// fail: a claim failed; failed runs: a run failed; error: the file was refused.
std::string outcome_status(const RunOutcome& outcome, const std::string& error);

// The JUnit document of one `run` (one experiment) or of a `suite`.
std::string junit_xml(const std::string& name, const std::vector<CiExperiment>& experiments);

// Refuses (ConfigError, exit 2) a --junit FILE that cannot be written: a
// folder, or a file in a folder that does not exist; before anything runs.
void check_junit_file(const std::filesystem::path& file);
// Writes the document atomically (nothing half-written is left).
void write_junit(const std::filesystem::path& file, const std::string& xml);

// summary.md of one experiment's output folder: links relative to it.
std::string run_summary_markdown(const CiExperiment& e);
// summary.md of a suite's output folder: each experiment's line, its failed
// claims, and its first figure; links relative to the suite's folder.
std::string suite_summary_markdown(const std::string& title, const std::vector<CiExperiment>& experiments);

}  // namespace delaylab::cli
