// libFuzzer harness over the result store reader (result_store.hpp): the
// input is a results.sqlite file, as `delaylab merge` and `--resume` open
// it. It is written to a scratch file and read as merge reads it (read
// only): its meta table against itself (ResultStore::open), its chunks, and
// every row loaded into a GridAccumulator of the store's own plan. An input
// passes when it is read or refused with a delaylab::Error (a "damaged
// store: …" or "not a delaylab result store" message); anything else that
// escapes (a JSON type error, bad_alloc, std::out_of_range) aborts, as do
// the sanitizers' findings.
//
//   cmake --preset fuzz && cmake --build build-fuzz --target fuzz_store
//   build-fuzz/bin/fuzz_store tests/fuzz/store_corpus
//
// The same file builds fuzz_store_replay (every build): each file of
// tests/fuzz/store_regressions/ and store_corpus/ through this function.
#include "result_store.hpp"

#include <delaylab/errors.hpp>

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

// A grid beyond this many runs is read for its meta table and chunk list
// only: the accumulator holds a record per run (a store may say 10^15).
constexpr std::uint64_t max_loaded_runs = 1'000'000;

const std::filesystem::path& scratch_file() {
  static const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("delaylab_fuzz_store_" + std::to_string(::getpid()) + ".sqlite");
  return file;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path& file = scratch_file();
  std::error_code ec;
  for (const char* suffix : {"-wal", "-shm", "-journal"}) std::filesystem::remove(file.string() + suffix, ec);
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    (void)delaylab::ResultStore::holds_nothing(file);
    const delaylab::ResultStore store = delaylab::ResultStore::open(file, false);
    const delaylab::StoreIdentity& id = store.identity();
    (void)store.chunks();
    if (std::uint64_t(id.cells) * std::uint64_t(id.replicates) <= max_loaded_runs) {
      const delaylab::ChunkPlan plan(id.cells, id.replicates, id.chunk_runs);
      delaylab::GridAccumulator acc(plan, id.keep_runs);
      store.load(acc);
    }
  } catch (const delaylab::Error&) {
    // a refusal with a message: what the user sees, exit code 2
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_store: an internal error escaped: %s\n", e.what());
    std::abort();
  }
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::filesystem::remove(file.string() + suffix, ec);
  return 0;
}
