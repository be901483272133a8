// The delaylab command allocates with jemalloc (core/cli/CMakeLists.txt),
// configured here: jemalloc reads this string at its start, before main.
//
// A grid's cells are millions of small blocks, made in parallel and held
// until the report is written. With glibc's malloc, a 10 000-point exact
// curve spent about a third of its time in the allocator and in the page
// faults of a heap that grows 4 KB at a time; jemalloc's arenas take far
// fewer trips into the kernel (docs/architecture.md, "Memory").
//
// Its heap is not backed with transparent huge pages ("thp:always", as it
// once was): the kernel clears a whole 2 MB page on its first touch, for a
// figure's scratch image or a workspace that uses a fraction of it, and
// that clearing was 14% of a W1 run's CPU samples. Small pages were faster
// for every command measured (docs/architecture.md, "Memory").
extern "C" {
// jemalloc's documented way for a program to set its options (jemalloc(3), "TUNING")
extern const char* const malloc_conf;
const char* const malloc_conf = "thp:default,metadata_thp:disabled";
}
