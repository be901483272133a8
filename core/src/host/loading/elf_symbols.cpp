#include "elf_symbols.hpp"

#include <elf.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace delaylab {

namespace {

// A table larger than this is no plausible library's (ours have a few dozen
// symbols); refusing it bounds what a file can make us allocate.
constexpr std::uint64_t max_table_bytes = std::uint64_t{64} << 20;

class ReadOnlyFile {
 public:
  explicit ReadOnlyFile(const std::filesystem::path& file) {
    // O_NONBLOCK: opening a FIFO does not wait for a writer; fstat refuses it.
    fd_ = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd_ < 0) throw std::runtime_error(std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw std::runtime_error("not a regular file");
    }
    size_ = static_cast<std::uint64_t>(st.st_size);
  }
  ~ReadOnlyFile() { ::close(fd_); }
  std::uint64_t size() const noexcept { return size_; }
  ReadOnlyFile(const ReadOnlyFile&) = delete;
  ReadOnlyFile& operator=(const ReadOnlyFile&) = delete;

  // `size` bytes at `offset` into `out`; throws naming `what` when they are
  // not all inside the file.
  void read(std::uint64_t offset, void* out, std::uint64_t size, const char* what) const {
    if (offset > size_ || size > size_ - offset)
      throw std::runtime_error(std::string("truncated or inconsistent ELF file: the ") + what + " lies outside it");
    auto* p = static_cast<char*>(out);
    while (size > 0) {
      const ssize_t n = ::pread(fd_, p, size, static_cast<off_t>(offset));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) throw std::runtime_error(std::string("cannot read the ") + what);
      p += n;
      offset += static_cast<std::uint64_t>(n);
      size -= static_cast<std::uint64_t>(n);
    }
  }

 private:
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

template <class T>
std::vector<T> read_table(const ReadOnlyFile& f, const Elf64_Shdr& section, const char* what) {
  if (section.sh_size > max_table_bytes)
    throw std::runtime_error(std::string("implausibly large ") + what + " (" + std::to_string(section.sh_size) +
                             " bytes)");
  std::vector<T> table(static_cast<std::size_t>(section.sh_size / sizeof(T)));
  f.read(section.sh_offset, table.data(), table.size() * sizeof(T), what);
  return table;
}

}  // namespace

bool elf_exports_symbol(const std::filesystem::path& file, std::string_view symbol) {
  const ReadOnlyFile f(file);
  if (f.size() < SELFMAG) throw std::runtime_error("not an ELF file");
  Elf64_Ehdr header;
  f.read(0, header.e_ident, SELFMAG, "ELF magic number");
  if (std::memcmp(header.e_ident, ELFMAG, SELFMAG) != 0) throw std::runtime_error("not an ELF file");
  f.read(0, &header, sizeof header, "ELF header");
  constexpr unsigned char native_order = std::endian::native == std::endian::little ? ELFDATA2LSB : ELFDATA2MSB;
  if (header.e_ident[EI_CLASS] != ELFCLASS64 || header.e_ident[EI_DATA] != native_order)
    throw std::runtime_error("not a 64-bit ELF file of this machine's byte order");
  if (header.e_type != ET_DYN) throw std::runtime_error("an ELF file, but not a shared library");
  if (header.e_shnum == 0 || header.e_shentsize != sizeof(Elf64_Shdr))
    throw std::runtime_error("an ELF shared library without a readable section table");

  std::vector<Elf64_Shdr> sections(header.e_shnum);
  f.read(header.e_shoff, sections.data(), sections.size() * sizeof(Elf64_Shdr), "section table");
  for (const Elf64_Shdr& s : sections) {
    if (s.sh_type != SHT_DYNSYM) continue;
    if (s.sh_entsize != sizeof(Elf64_Sym) || s.sh_link >= sections.size() ||
        sections[s.sh_link].sh_type != SHT_STRTAB)
      throw std::runtime_error("inconsistent dynamic symbol table");
    const auto symbols = read_table<Elf64_Sym>(f, s, "dynamic symbol table");
    const auto names = read_table<char>(f, sections[s.sh_link], "dynamic string table");
    for (const Elf64_Sym& sym : symbols) {
      const unsigned binding = ELF64_ST_BIND(sym.st_info);
      if (sym.st_shndx == SHN_UNDEF || (binding != STB_GLOBAL && binding != STB_WEAK)) continue;
      if (sym.st_name >= names.size()) throw std::runtime_error("a symbol's name lies outside the string table");
      // the name ends at the first NUL, or the table's end
      const char* begin = names.data() + sym.st_name;
      const std::size_t room = names.size() - sym.st_name;
      if (std::string_view(begin, ::strnlen(begin, room)) == symbol) return true;
    }
  }
  return false;
}

}  // namespace delaylab
