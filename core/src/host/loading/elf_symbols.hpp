// Whether a library file exports a symbol, read from its ELF headers without
// loading it, so that a library that is no plugin never runs its constructors
// inside delaylab.
//
// Only the dynamic symbol table is read (what dlsym() searches; stripped
// libraries keep it), with every offset and size checked against the file:
// garbage, truncated or inconsistent files are refused with a reason, never
// read out of bounds. Boost.DLL's library_info was not used: in Boost 1.74 it
// reads only the static symbol table (empty in a stripped library), and it
// indexes the file's tables unchecked (a mutated plugin crashed it).
// This keeps stray libraries out; it is no defence against a crafted one,
// which could as well be a plugin.
#pragma once

#include <filesystem>
#include <string_view>

namespace delaylab {

// True if `file`, a 64-bit ELF shared object of this byte order, defines the
// global `symbol` in its dynamic symbol table; false if it does not. Throws
// std::runtime_error saying why when the file cannot be read or is no such
// object. Opens only regular files (a FIFO is refused, not waited on).
bool elf_exports_symbol(const std::filesystem::path& file, std::string_view symbol);

}  // namespace delaylab
