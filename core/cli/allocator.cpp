// The delaylab command allocates with jemalloc (core/cli/CMakeLists.txt),
// configured here: jemalloc reads this string at its start, before main.
//
// A grid's cells are millions of small blocks, made in parallel and held
// until the report is written. With glibc's malloc, a 10 000-point exact
// curve spent about a third of its time in the allocator and in the page
// faults of a heap that grows 4 KB at a time (50 000 faults); jemalloc,
// asked to back its heap with transparent huge pages where the kernel
// offers them on request, takes 5 000 (docs/architecture.md, "Memory").
// Where the kernel has no huge pages, jemalloc uses small ones silently.
extern "C" {
// jemalloc's documented way for a program to set its options (jemalloc(3), "TUNING")
extern const char* const malloc_conf;
const char* const malloc_conf = "thp:always,metadata_thp:auto";
}
