// `delaylab examples`: the example experiments of this delaylab's own tree
// (<prefix>/share/delaylab/examples, installed by `make install`, and
// copied into the build tree the same way), one line each, so an installed
// delaylab can be tried without the source tree.
#include "common.hpp"

#include <algorithm>
#include <fstream>
#include <iostream>

namespace delaylab::cli {

namespace {

// <prefix>/share/delaylab of the running program: its bin/ sits in <prefix>.
std::filesystem::path data_folder() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot find the examples: the running program's location is unknown");
  return exe.parent_path().parent_path() / DELAYLAB_DATA_SUBDIR;
}

// The first sentence of the file's opening comment, which says what it
// shows: the comment's lines joined, up to the first '.' that ends a
// sentence outside parentheses ("(Fig. 7, …)" does not end one), so that a
// sentence running over several lines is not cut.
std::string first_sentence(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string text;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind('#', 0) != 0) {
      if (text.empty()) continue;
      break;
    }
    line.erase(0, line.find_first_not_of("# "));
    if (line.empty() || line.rfind("---", 0) == 0) {
      if (text.empty()) continue;
      break;  // the end of the opening paragraph
    }
    text += (text.empty() ? "" : " ") + line;
  }
  int depth = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '(') ++depth;
    if (text[i] == ')' && depth > 0) --depth;
    if (text[i] == '.' && depth == 0 && (i + 1 == text.size() || text[i + 1] == ' ')) return text.substr(0, i + 1);
  }
  return text;
}

}  // namespace

std::filesystem::path examples_folder() { return data_folder() / "examples"; }

int command_examples(const CommonOptions&) {
  const std::filesystem::path data = data_folder();
  const std::filesystem::path dir = examples_folder();
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.path().extension() == ".toml") files.push_back(e.path());
  if (ec || files.empty())
    throw Error("no example experiments in " + dir.string() + " (this delaylab was installed without them?)");
  std::sort(files.begin(), files.end());
  std::size_t width = 0;
  for (const auto& f : files) width = std::max(width, f.stem().string().size());
  std::cout << "Example experiments in " << dir.string() << ":\n";
  for (const auto& f : files) {
    std::string stem = f.stem().string();
    stem.resize(width, ' ');
    std::cout << "  " << stem << "  " << first_sentence(f) << '\n';
  }
  std::cout << "\nRun one: delaylab run " << (dir / (files.front().filename())).string()
            << "\n  (outputs go to out/<name>/ in the working folder; open out/<name>/index.html)\n";
  if (std::filesystem::is_directory(data / "walgama1989", ec))
    std::cout << "The paper's experiments, in one report: delaylab suite " << (data / "walgama1989").string() << '\n';
  if (std::filesystem::exists(data / "docs" / "README.md", ec))
    std::cout << "Documentation: " << (data / "docs" / "README.md").string() << '\n';
  return exit_ok;
}

}  // namespace delaylab::cli
