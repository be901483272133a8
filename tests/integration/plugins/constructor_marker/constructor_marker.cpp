// A shared library that is no plugin and whose constructor leaves a file at
// $DELAYLAB_ITEST_MARKER when the library is loaded. The tests place it
// where delaylab must not run code from (a plugin folder, the working folder
// under the names of the libraries delaylab needs) and check that the file
// does not appear.
#include <cstdio>
#include <cstdlib>

namespace {

struct LeaveMarker {
  LeaveMarker() {
    if (const char* path = std::getenv("DELAYLAB_ITEST_MARKER"))
      if (std::FILE* f = std::fopen(path, "a")) {
        std::fputs("constructor ran\n", f);
        std::fclose(f);
      }
  }
} leave_marker;

}  // namespace
