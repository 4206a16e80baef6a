#pragma once
// Binary checkpoints: the exact state of a run, in typed, named sections, so that a run stopped
// and restored continues bit for bit (docs/checkpoint.md has the byte layout).
//
// A checkpoint is a list of sections. Each has a name (1–128 characters of [A-Za-z0-9_.-/],
// unique), a type (raw bytes, text, a list of strings, or an array of int8, uint32, int64,
// uint64, float32 or float64) and its data. The file is a 32-byte header (magic "GRANUMCK",
// format version, section count, payload size, CRC-32 of the payload, CRC-32 of the header)
// followed by the sections; every number is little-endian, every float its IEEE-754 bits.
//
//   io::checkpoint c;
//   io::save_system(c, sys, p);                      // particles, ledger, box, neighbour list
//   c.put_parameters("run.parameters", {{"cycles", "200"}, ...});
//   c.put_value<std::uint64_t>("run.step", step);
//   c.save(output + "/checkpoint.bin");              // atomically
//
//   const auto c = io::checkpoint::load(path);       // refuses anything malformed
//   io::check_parameters(c.parameters("run.parameters"), current, {"threads", "cycles"});
//   io::restore_system(c, sys, p);                   // into a freshly constructed system
//
// save() writes a temporary file beside the target, flushes and fsyncs it, renames it over the
// target and fsyncs the directory: the target is always either the previous checkpoint or the
// new one, whatever fails or kills the writer (POSIX calls: open, write, fsync, rename). The reader
// refuses with an invalid_input that names the source and the problem: a wrong magic or version, a
// truncated or oversized file, a checksum mismatch, malformed sections, and in restore_system a
// state that does not fit the system (another law, dimension or scalar type, counts that disagree,
// non-finite values). It allocates no more than the input holds and stops at the limits of
// checkpoint_limits.

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <istream>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <typeinfo>
#include <utility>
#include <vector>

#include "granum/boundary/periodic_box.hpp"
#include "granum/core/error.hpp"
#include "granum/core/particles.hpp"
#include "granum/core/rotating_particles.hpp"
#include "granum/neighbor/verlet_list.hpp"
#include "granum/particle_system.hpp"

namespace granum::io {

/// CRC-32 of IEEE 802.3 (reflected polynomial 0xEDB88320, initial value and final xor
/// 0xFFFFFFFF: the checksum of zlib, PNG and gzip); crc continues an earlier call.
inline std::uint32_t crc32(const unsigned char* data, std::size_t size, std::uint32_t crc = 0) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
      std::uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

/// The type of a section's data.
enum class section_type : std::uint8_t {
  bytes = 1,    ///< raw bytes
  text = 2,     ///< UTF-8 text (not checked)
  strings = 3,  ///< a list of strings, each a uint32 length and its bytes
  int8 = 4,
  uint32 = 5,
  int64 = 6,
  uint64 = 7,
  float32 = 8,
  float64 = 9,
};

inline const char* to_string(section_type t) noexcept {
  switch (t) {
    case section_type::bytes:
      return "bytes";
    case section_type::text:
      return "text";
    case section_type::strings:
      return "strings";
    case section_type::int8:
      return "int8";
    case section_type::uint32:
      return "uint32";
    case section_type::int64:
      return "int64";
    case section_type::uint64:
      return "uint64";
    case section_type::float32:
      return "float32";
    case section_type::float64:
      return "float64";
  }
  return "unknown";
}

/// The section type of an array element type.
template <class T>
constexpr section_type section_type_of() {
  if constexpr (std::is_same_v<T, std::int8_t>) {
    return section_type::int8;
  } else if constexpr (std::is_same_v<T, std::uint32_t>) {
    return section_type::uint32;
  } else if constexpr (std::is_same_v<T, std::int64_t>) {
    return section_type::int64;
  } else if constexpr (std::is_same_v<T, std::uint64_t>) {
    return section_type::uint64;
  } else if constexpr (std::is_same_v<T, float>) {
    return section_type::float32;
  } else {
    static_assert(std::is_same_v<T, double>,
                  "checkpoint arrays hold int8, uint32, int64, uint64, float or double");
    return section_type::float64;
  }
}

/// Bounds the reader never exceeds (the defaults fit 10⁸ particles in 3D).
struct checkpoint_limits {
  std::size_t max_sections = 4096;
  std::uint64_t max_payload_bytes = std::uint64_t(1) << 40;
  std::uint64_t max_section_bytes = std::uint64_t(1) << 38;
  std::size_t max_strings = std::size_t(1) << 20;  ///< entries of one strings section
  std::size_t max_particles = std::size_t(1) << 28;
};

/// Parameters as (name, value) text pairs, in the order a run lists them.
using parameter_list = std::vector<std::pair<std::string, std::string>>;

/// Where save() may be made to fail in a test: called after each stage, an exception thrown by
/// the hook aborts the write there.
enum class write_stage { opened, half_written, written, synced, renamed };
using write_hook = std::function<void(write_stage)>;

class checkpoint {
 public:
  static constexpr char magic[8] = {'G', 'R', 'A', 'N', 'U', 'M', 'C', 'K'};
  static constexpr std::uint32_t format_version = 1;
  static constexpr std::size_t header_size = 32;
  static constexpr std::size_t max_name_length = 128;

  // ---- building ----
  void put_bytes(std::string_view name, const void* data, std::size_t size) {
    append(name, section_type::bytes, static_cast<const unsigned char*>(data), size);
  }
  void put_text(std::string_view name, std::string_view text) {
    append(name, section_type::text, reinterpret_cast<const unsigned char*>(text.data()),
           text.size());
  }
  void put_strings(std::string_view name, const std::vector<std::string>& strings) {
    std::vector<unsigned char> data;
    for (const auto& s : strings) {
      if (s.size() > 0xFFFFFFFFu)
        throw invalid_input(
            granum::detail::concat("checkpoint section '", name, "': a string is too long"));
      put_le<std::uint32_t>(data, std::uint32_t(s.size()));
      data.insert(data.end(), s.begin(), s.end());
    }
    append(name, section_type::strings, data.data(), data.size());
  }
  void put_parameters(std::string_view name, const parameter_list& parameters) {
    std::vector<std::string> flat;
    for (const auto& [key, value] : parameters) {
      flat.push_back(key);
      flat.push_back(value);
    }
    put_strings(name, flat);
  }
  /// A section of any type from its encoded data (e.g. copied from another checkpoint's data()).
  void put_section(std::string_view name, section_type type, std::span<const unsigned char> data) {
    if (std::uint8_t(type) < 1 || std::uint8_t(type) > 9)
      throw invalid_input(
          granum::detail::concat("checkpoint section '", name, "': unknown type ", int(type)));
    if (type == section_type::strings) decode_strings(name, data);
    append(name, type, data.data(), data.size());
  }
  template <class T>
  void put_array(std::string_view name, std::span<const T> values) {
    std::vector<unsigned char> data(values.size() * sizeof(T));
    for (std::size_t k = 0; k < values.size(); ++k)
      store_le(data.data() + k * sizeof(T), values[k]);
    append(name, section_type_of<T>(), data.data(), data.size());
  }
  template <class T>
  void put_array(std::string_view name, const std::vector<T>& values) {
    put_array(name, std::span<const T>(values));
  }
  template <class T>
  void put_value(std::string_view name, T value) {
    put_array(name, std::span<const T>(&value, 1));
  }

  // ---- reading ----
  std::size_t size() const noexcept { return index_.size(); }
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& e : index_) out.push_back(e.name);
    return out;
  }
  bool contains(std::string_view name) const noexcept { return find(name) != nullptr; }
  section_type type_of(std::string_view name) const { return entry(name).type; }
  /// The data of a section of any type.
  std::span<const unsigned char> data(std::string_view name) const {
    const auto& e = entry(name);
    return {payload_.data() + e.offset, e.size};
  }
  std::vector<unsigned char> bytes(std::string_view name) const {
    const auto d = typed(name, section_type::bytes);
    return {d.begin(), d.end()};
  }
  std::string text(std::string_view name) const {
    const auto d = typed(name, section_type::text);
    return {d.begin(), d.end()};
  }
  std::vector<std::string> strings(std::string_view name) const {
    return decode_strings(name, typed(name, section_type::strings));
  }
  parameter_list parameters(std::string_view name) const {
    const auto flat = strings(name);
    if (flat.size() % 2 != 0) refuse_section(name, "holds an odd number of strings, not pairs");
    parameter_list out;
    for (std::size_t k = 0; k < flat.size(); k += 2) out.emplace_back(flat[k], flat[k + 1]);
    return out;
  }
  /// The values of an array section of type T; with expected given, exactly that many.
  template <class T>
  std::vector<T> array(std::string_view name, std::size_t expected = std::size_t(-1)) const {
    const auto d = typed(name, section_type_of<T>());
    if (d.size() % sizeof(T) != 0)
      refuse_section(name,
                     granum::detail::concat("has ", d.size(), " bytes, not a whole number of ",
                                            to_string(section_type_of<T>()), " values"));
    const std::size_t count = d.size() / sizeof(T);
    if (expected != std::size_t(-1) && count != expected)
      refuse_section(name, granum::detail::concat("has ", count, " values, expected ", expected));
    std::vector<T> out(count);
    for (std::size_t k = 0; k < count; ++k) out[k] = get_le<T>(d.data() + k * sizeof(T));
    return out;
  }
  template <class T>
  T value(std::string_view name) const {
    return array<T>(name, 1)[0];
  }

  // ---- files ----
  /// Header and payload, as save() writes them.
  void write(std::ostream& out) const {
    const auto h = header();
    out.write(reinterpret_cast<const char*>(h.data()), std::streamsize(h.size()));
    out.write(reinterpret_cast<const char*>(payload_.data()), std::streamsize(payload_.size()));
    if (!out) throw run_error("writing a checkpoint failed");
  }

  /// Writes to path atomically (see the header); hook, if given, is called after each stage.
  void save(const std::string& path, const write_hook& hook = {}) const {
    const std::filesystem::path target(path);
    const std::string temporary = path + ".partial";
    const auto failed = [&](const char* what) {
      return run_error(granum::detail::concat("checkpoint '", path, "': ", what, " '", temporary,
                                              "' failed: ", std::strerror(errno)));
    };
    const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw failed("creating");
    bool closed = false;
    try {
      if (hook) hook(write_stage::opened);
      const auto h = header();
      write_all(fd, h.data(), h.size(), failed);
      const std::size_t half = payload_.size() / 2;
      write_all(fd, payload_.data(), half, failed);
      if (hook) hook(write_stage::half_written);
      write_all(fd, payload_.data() + half, payload_.size() - half, failed);
      if (hook) hook(write_stage::written);
      if (::fsync(fd) != 0) throw failed("syncing");
      if (hook) hook(write_stage::synced);
      if (::close(fd) != 0) {
        closed = true;  // the descriptor is gone either way
        throw failed("closing");
      }
      closed = true;
      if (std::rename(temporary.c_str(), path.c_str()) != 0) throw failed("renaming");
    } catch (...) {
      if (!closed) ::close(fd);
      ::unlink(temporary.c_str());
      throw;
    }
    const std::string directory =
        target.has_parent_path() ? target.parent_path().string() : std::string(".");
    const int dir = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dir < 0 || ::fsync(dir) != 0) {
      const int error = errno;
      if (dir >= 0) ::close(dir);
      throw run_error(granum::detail::concat("checkpoint '", path, "': syncing the directory '",
                                             directory, "' failed: ", std::strerror(error)));
    }
    ::close(dir);
    if (hook) hook(write_stage::renamed);
  }

  /// Reads a checkpoint; `source` names it in errors.
  static checkpoint read(std::istream& in, const std::string& source = "checkpoint",
                         const checkpoint_limits& limits = {}) {
    checkpoint c;
    c.source_ = source;
    unsigned char h[header_size];
    in.read(reinterpret_cast<char*>(h), header_size);
    const auto got = std::size_t(in.gcount());
    if (got < 8 || std::memcmp(h, magic, 8) != 0) {
      if (got < 8 && std::memcmp(h, magic, got) == 0)
        c.refuse(
            granum::detail::concat("truncated: ", got, " of the header's ", header_size, " bytes"));
      c.refuse("not a granum checkpoint (the file does not start with GRANUMCK)");
    }
    if (got < header_size)
      c.refuse(
          granum::detail::concat("truncated: ", got, " of the header's ", header_size, " bytes"));
    if (get_le<std::uint32_t>(h + 28) != crc32(h, 28))
      c.refuse("the header's checksum does not match: the file is corrupt");
    const auto version = get_le<std::uint32_t>(h + 8);
    if (version != format_version)
      c.refuse(granum::detail::concat("format version ", version, "; this granum reads version ",
                                      format_version));
    const auto sections = get_le<std::uint32_t>(h + 12);
    const auto payload_size = get_le<std::uint64_t>(h + 16);
    if (sections > limits.max_sections)
      c.refuse(
          granum::detail::concat(sections, " sections, more than the limit ", limits.max_sections));
    if (payload_size > limits.max_payload_bytes)
      c.refuse(granum::detail::concat("a payload of ", payload_size, " bytes, more than the limit ",
                                      limits.max_payload_bytes));
    // read in growing chunks: a header that claims more than the input holds costs nothing
    std::size_t have = 0;
    std::size_t chunk = std::size_t(1) << 16;
    while (have < payload_size) {
      const std::size_t want = std::size_t(std::min<std::uint64_t>(payload_size - have, chunk));
      c.payload_.resize(have + want);
      in.read(reinterpret_cast<char*>(c.payload_.data() + have), std::streamsize(want));
      have += std::size_t(in.gcount());
      if (std::size_t(in.gcount()) < want)
        c.refuse(granum::detail::concat("truncated: ", have, " of the payload's ", payload_size,
                                        " bytes"));
      chunk = std::min<std::size_t>(chunk * 2, std::size_t(1) << 26);
    }
    if (in.peek() != std::char_traits<char>::eof())
      c.refuse(granum::detail::concat("bytes after the payload of ", payload_size, " bytes"));
    if (crc32(c.payload_.data(), c.payload_.size()) != get_le<std::uint32_t>(h + 24))
      c.refuse("the payload's checksum does not match: the file is corrupt");
    c.parse(sections, limits);
    return c;
  }

  /// Reads the checkpoint at path.
  static checkpoint load(const std::string& path, const checkpoint_limits& limits = {}) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
      throw invalid_input(granum::detail::concat("checkpoint '", path,
                                                 "': cannot open it: ", std::strerror(errno)));
    return read(in, "checkpoint '" + path + "'", limits);
  }

  const std::string& source() const noexcept { return source_; }

  /// Refuses with the source and the section named (for readers of sections).
  [[noreturn]] void refuse_section(std::string_view name, const std::string& what) const {
    refuse(granum::detail::concat("section '", name, "' ", what));
  }

 private:
  struct index_entry {
    std::string name;
    section_type type;
    std::size_t offset;  // of the data in payload_
    std::size_t size;
  };

  /// The unsigned integer of T's size.
  template <class T>
  using bits_of = std::conditional_t<
      sizeof(T) == 1, std::uint8_t,
      std::conditional_t<sizeof(T) == 2, std::uint16_t,
                         std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;

  template <class T>
  static void store_le(unsigned char* out, T value) {
    const auto bits = std::bit_cast<bits_of<T>>(value);
    for (std::size_t k = 0; k < sizeof(T); ++k)
      out[k] = static_cast<unsigned char>(bits >> (8 * k));
  }
  template <class T>
  static void put_le(std::vector<unsigned char>& out, T value) {
    out.resize(out.size() + sizeof(T));
    store_le(out.data() + out.size() - sizeof(T), value);
  }
  template <class T>
  static T get_le(const unsigned char* p) {
    using U = bits_of<T>;
    U bits = 0;
    for (std::size_t k = 0; k < sizeof(T); ++k) bits = U(bits | (U(p[k]) << (8 * k)));
    return std::bit_cast<T>(bits);
  }

  static bool valid_name(std::string_view name) noexcept {
    if (name.empty() || name.size() > max_name_length) return false;
    return std::all_of(name.begin(), name.end(), [](char ch) {
      return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
             ch == '_' || ch == '.' || ch == '-' || ch == '/';
    });
  }

  [[noreturn]] void refuse(const std::string& what) const {
    throw invalid_input(granum::detail::concat(source_, ": ", what));
  }

  const index_entry* find(std::string_view name) const noexcept {
    for (const auto& e : index_)
      if (e.name == name) return &e;
    return nullptr;
  }
  const index_entry& entry(std::string_view name) const {
    const index_entry* e = find(name);
    if (!e) refuse(granum::detail::concat("has no section '", name, "'"));
    return *e;
  }
  std::span<const unsigned char> typed(std::string_view name, section_type type) const {
    const auto& e = entry(name);
    if (e.type != type)
      refuse_section(
          name, granum::detail::concat("is ", to_string(e.type), ", expected ", to_string(type)));
    return {payload_.data() + e.offset, e.size};
  }

  std::vector<std::string> decode_strings(std::string_view name, std::span<const unsigned char> d,
                                          std::size_t max_strings = std::size_t(-1)) const {
    std::vector<std::string> out;
    std::size_t at = 0;
    while (at < d.size()) {
      if (out.size() >= max_strings)
        refuse_section(name, granum::detail::concat("has more than ", max_strings, " strings"));
      if (d.size() - at < 4) refuse_section(name, "ends inside a string's length");
      const auto length = get_le<std::uint32_t>(d.data() + at);
      at += 4;
      if (length > d.size() - at)
        refuse_section(name, granum::detail::concat("has a string of ", length, " bytes where ",
                                                    d.size() - at, " remain"));
      out.emplace_back(reinterpret_cast<const char*>(d.data() + at), length);
      at += length;
    }
    return out;
  }

  void append(std::string_view name, section_type type, const unsigned char* data,
              std::size_t size) {
    if (!valid_name(name))
      throw invalid_input(granum::detail::concat(
          "checkpoint section name '", name, "' is not 1 to 128 characters of [A-Za-z0-9_.-/]"));
    if (find(name))
      throw invalid_input(
          granum::detail::concat("checkpoint section '", name, "' is already present"));
    put_le<std::uint16_t>(payload_, std::uint16_t(name.size()));
    payload_.push_back(static_cast<unsigned char>(type));
    payload_.push_back(0);
    payload_.insert(payload_.end(), name.begin(), name.end());
    put_le<std::uint64_t>(payload_, std::uint64_t(size));
    const std::size_t offset = payload_.size();
    payload_.insert(payload_.end(), data, data + size);
    index_.push_back({std::string(name), type, offset, size});
  }

  std::array<unsigned char, header_size> header() const {
    std::vector<unsigned char> h(magic, magic + 8);
    put_le<std::uint32_t>(h, format_version);
    put_le<std::uint32_t>(h, std::uint32_t(index_.size()));
    put_le<std::uint64_t>(h, std::uint64_t(payload_.size()));
    put_le<std::uint32_t>(h, crc32(payload_.data(), payload_.size()));
    put_le<std::uint32_t>(h, crc32(h.data(), h.size()));
    std::array<unsigned char, header_size> out;
    std::copy(h.begin(), h.end(), out.begin());
    return out;
  }

  void parse(std::uint32_t sections, const checkpoint_limits& limits) {
    std::size_t at = 0;
    const std::size_t end = payload_.size();
    for (std::uint32_t s = 0; s < sections; ++s) {
      if (end - at < 4)
        refuse(granum::detail::concat("section ", s, " of ", sections,
                                      ": the payload ends in its header"));
      const std::size_t length = get_le<std::uint16_t>(payload_.data() + at);
      const auto type = payload_[at + 2];
      const auto reserved = payload_[at + 3];
      at += 4;
      if (length == 0 || length > max_name_length || end - at < length + 8)
        refuse(granum::detail::concat("section ", s, " of ", sections, ": a name of ", length,
                                      " bytes does not fit"));
      const std::string name(reinterpret_cast<const char*>(payload_.data() + at), length);
      at += length;
      if (!valid_name(name))
        refuse(granum::detail::concat("section ", s, " of ", sections,
                                      ": the name is not made of [A-Za-z0-9_.-/]"));
      if (find(name)) refuse(granum::detail::concat("section '", name, "' appears twice"));
      if (type < 1 || type > 9 || reserved != 0)
        refuse(granum::detail::concat("section '", name, "' has an unknown type ", int(type)));
      const auto size = get_le<std::uint64_t>(payload_.data() + at);
      at += 8;
      if (size > limits.max_section_bytes)
        refuse(granum::detail::concat("section '", name, "' holds ", size,
                                      " bytes, more than the limit ", limits.max_section_bytes));
      if (size > end - at)
        refuse(granum::detail::concat("section '", name, "' holds ", size, " bytes where ",
                                      end - at, " remain"));
      index_.push_back({name, section_type(type), at, std::size_t(size)});
      if (section_type(type) == section_type::strings)
        decode_strings(name, {payload_.data() + at, std::size_t(size)}, limits.max_strings);
      at += std::size_t(size);
    }
    if (at != end)
      refuse(granum::detail::concat(end - at, " bytes after the last of ", sections, " sections"));
  }

  template <class Failed>
  static void write_all(int fd, const unsigned char* data, std::size_t size, const Failed& failed) {
    while (size > 0) {
      const ::ssize_t n = ::write(fd, data, size);
      if (n < 0) {
        if (errno == EINTR) continue;
        throw failed("writing");
      }
      data += n;
      size -= std::size_t(n);
    }
  }

  std::string source_ = "checkpoint";
  std::vector<unsigned char> payload_;
  std::vector<index_entry> index_;
};

/// Refuses the first parameter of `current` that `saved` lacks or gives another value, then the
/// first of `saved` that `current` lacks, except those named in may_differ; `what` names the
/// list in the message ("checkpoint parameter 'cycles' is '2' in the checkpoint but '3' here").
/// A parameter that `saved` lacks is accepted when `defaults` holds it with the value it has here.
/// The caller lists there only parameters added after the checkpoint format whose default is what
/// the program did before them, so that such a parameter, left at its default, does not stop an
/// older run from resuming. The parameters named in `paths` are file paths: two values that
/// differ as text but name the same file from the current directory ("out/run" and
/// "/home/me/out/run", or "a/../out/run") are the same.
inline void check_parameters(const parameter_list& saved, const parameter_list& current,
                             std::initializer_list<std::string_view> may_differ = {},
                             std::string_view what = "checkpoint parameter",
                             const parameter_list& defaults = {},
                             std::initializer_list<std::string_view> paths = {}) {
  auto exempt = [&](const std::string& name) {
    return std::find(may_differ.begin(), may_differ.end(), name) != may_differ.end();
  };
  auto same = [&](const std::string& name, const std::string& a, const std::string& b) {
    if (a == b) return true;
    if (a.empty() || b.empty() || std::find(paths.begin(), paths.end(), name) == paths.end())
      return false;
    std::error_code error;
    const auto resolved = [&](const std::string& text) {
      const auto absolute = std::filesystem::absolute(text, error);
      return error ? absolute : std::filesystem::weakly_canonical(absolute, error);
    };
    const auto ca = resolved(a);
    if (error) return false;
    const auto cb = resolved(b);
    return !error && ca == cb;
  };
  auto lookup = [](const parameter_list& list, const std::string& name) -> const std::string* {
    for (const auto& [key, value] : list)
      if (key == name) return &value;
    return nullptr;
  };
  for (const auto& [name, value] : current) {
    if (exempt(name)) continue;
    const std::string* old = lookup(saved, name);
    if (!old) {
      if (const std::string* d = lookup(defaults, name); d && *d == value) continue;
      throw invalid_input(granum::detail::concat(what, " '", name, "' is '", value,
                                                 "' here but missing from the checkpoint"));
    }
    if (!same(name, *old, value))
      throw invalid_input(granum::detail::concat(what, " '", name, "' is '", *old,
                                                 "' in the checkpoint but '", value, "' here"));
  }
  for (const auto& [name, value] : saved) {
    if (!exempt(name) && !lookup(current, name))
      throw invalid_input(granum::detail::concat(what, " '", name, "' is '", value,
                                                 "' in the checkpoint but not given here"));
  }
}

// ---- particle systems ----

namespace detail {

template <class T>
std::string exact_text(T value) {
  return granum::detail::concat(double(value));
}

template <class T>
std::string type_name() {
  return typeid(T).name();
}

}  // namespace detail

/// The parameters of a system that a restored state depends on: dimension, scalar type, the
/// law's type and coefficients, background friction, dashpot velocity, energy tracking, the
/// kernel's force partitions (they fix the order of the force sums), the box's drive and protocol
/// type, the search's type and skin. (Threads may differ: results do not depend on them.)
template <class System>
parameter_list describe_system(const System& sys) {
  using Law = typename System::law_type;
  using S = typename System::scalar_type;
  parameter_list out;
  out.emplace_back("dimension", granum::detail::concat(System::dimension));
  out.emplace_back("scalar", std::is_same_v<S, float> ? "float" : "double");
  out.emplace_back("law", detail::type_name<Law>());
  const auto& law = sys.law();
  if constexpr (requires { law.normal_stiffness; })
    out.emplace_back("law.normal_stiffness", detail::exact_text(law.normal_stiffness));
  if constexpr (requires { law.normal_damping; })
    out.emplace_back("law.normal_damping", detail::exact_text(law.normal_damping));
  using Damping = typename System::damping_type;
  out.emplace_back("damping", detail::type_name<Damping>());
  if constexpr (Damping::enabled) {
    out.emplace_back("damping.coefficient", detail::exact_text(sys.damping().coefficient));
    out.emplace_back("damping.frame", sys.damping().frame == damping::reference_frame::affine
                                          ? "affine"
                                          : "absolute");
  }
  if constexpr (requires { sys.options(); }) {
    out.emplace_back("dashpot",
                     sys.options().dashpot == dashpot_velocity::full ? "full" : "peculiar");
    out.emplace_back("track_energy", sys.options().track_energy ? "true" : "false");
    if constexpr (requires { sys.options().force_partitions; })
      out.emplace_back("force_partitions", granum::detail::concat(sys.options().force_partitions));
  }
  if constexpr (requires { requires System::frictional; }) {
    const auto& t = sys.tangential_law();
    out.emplace_back("tangential", detail::type_name<typename System::tangential_law_type>());
    if constexpr (requires { t.tangential_stiffness; })
      out.emplace_back("tangential.stiffness", detail::exact_text(t.tangential_stiffness));
    if constexpr (requires { t.effective_shear_modulus; })
      out.emplace_back("tangential.shear_modulus", detail::exact_text(t.effective_shear_modulus));
    out.emplace_back("tangential.damping", detail::exact_text(t.tangential_damping));
    out.emplace_back("tangential.friction", detail::exact_text(t.friction_coefficient));
    out.emplace_back("rolling", detail::type_name<typename System::rolling_type>());
    if constexpr (System::resists_rolling) {
      const auto& r = sys.rolling_resistance();
      out.emplace_back("rolling.stiffness", detail::exact_text(r.stiffness()));
      out.emplace_back("rolling.damping", detail::exact_text(r.damping()));
      out.emplace_back("rolling.friction", detail::exact_text(r.coefficient()));
    }
    out.emplace_back("body", detail::type_name<typename System::body_type>());
    out.emplace_back("walls", granum::detail::concat(sys.walls().size()));
  }
  out.emplace_back("boundary", detail::type_name<typename System::boundary_type>());
  out.emplace_back("search", detail::type_name<typename System::search_type>());
  if constexpr (requires { sys.search().options().skin_fraction; }) {
    out.emplace_back("search.skin_fraction",
                     detail::exact_text(sys.search().options().skin_fraction));
    out.emplace_back("search.skin_length", detail::exact_text(sys.search().options().skin_length));
  }
  return out;
}

namespace detail {

template <class S, int D>
std::vector<S> flatten(const std::vector<vec<S, D>>& x) {
  std::vector<S> out(x.size() * D);
  for (std::size_t i = 0; i < x.size(); ++i)
    for (int a = 0; a < D; ++a) out[i * D + a] = x[i][a];
  return out;
}

/// Angular velocities or torques as numbers: one per particle in 2D, three in 3D.
template <class S, class A>
std::vector<S> flatten_angular(const std::vector<A>& w) {
  if constexpr (std::is_arithmetic_v<A>) {
    return std::vector<S>(w.begin(), w.end());
  } else {
    return flatten<S, 3>(w);
  }
}

template <class S, int D>
vec<S, D> vector_at(const std::vector<S>& flat, std::size_t i) {
  vec<S, D> v;
  for (int a = 0; a < D; ++a) v[a] = flat[i * D + a];
  return v;
}

template <class T>
void require_finite_values(const checkpoint& c, std::string_view name,
                           const std::vector<T>& values) {
  for (std::size_t k = 0; k < values.size(); ++k)
    if (!std::isfinite(values[k]))
      c.refuse_section(name, granum::detail::concat("holds a non-finite value at ", k));
}

template <int D>
void put_search_state(checkpoint&, const std::string&, const stateless_search&) {}

template <int D>
void put_search_state(checkpoint& c, const std::string& prefix,
                      const neighbor::verlet_list_state<D>& s) {
  c.put_array<std::uint64_t>(prefix + ".list.counters",
                             {std::uint64_t(s.built_for), std::uint64_t(s.builds),
                              std::uint64_t(s.reorders), std::uint64_t(s.reordering)});
  std::vector<double> lengths{s.skin, s.range};
  for (int a = 0; a < D; ++a) lengths.push_back(s.build_lengths[a]);
  c.put_array<double>(prefix + ".list.lengths", lengths);
  c.put_array<double>(prefix + ".list.reference", flatten(s.reference));
  c.put_array<std::uint32_t>(prefix + ".list.first", s.first);
  c.put_array<std::uint32_t>(prefix + ".list.second", s.second);
  std::vector<std::int8_t> shifts;
  for (const auto& m : s.shifts) shifts.insert(shifts.end(), m.begin(), m.end());
  c.put_array<std::int8_t>(prefix + ".list.shifts", shifts);
}

template <int D>
void get_search_state(const checkpoint&, const std::string&, std::size_t, stateless_search&) {}

template <int D>
void get_search_state(const checkpoint& c, const std::string& prefix, std::size_t n,
                      neighbor::verlet_list_state<D>& s) {
  const auto counters = c.array<std::uint64_t>(prefix + ".list.counters", 4);
  s.built_for = counters[0] == std::uint64_t(-1) ? s.never_built : std::size_t(counters[0]);
  s.builds = std::size_t(counters[1]);
  s.reorders = std::size_t(counters[2]);
  if (counters[3] > 1) c.refuse_section(prefix + ".list.counters", "has a reordering flag > 1");
  s.reordering = counters[3] == 1;
  const auto lengths = c.array<double>(prefix + ".list.lengths", 2 + D);
  require_finite_values(c, prefix + ".list.lengths", lengths);
  s.skin = lengths[0];
  s.range = lengths[1];
  for (int a = 0; a < D; ++a) s.build_lengths[a] = lengths[2 + a];
  const std::size_t stored = s.built_for == s.never_built ? 0 : n;
  const auto reference = c.array<double>(prefix + ".list.reference", stored * D);
  require_finite_values(c, prefix + ".list.reference", reference);
  s.reference.resize(stored);
  for (std::size_t i = 0; i < stored; ++i) s.reference[i] = vector_at<double, D>(reference, i);
  s.first = c.array<std::uint32_t>(prefix + ".list.first");
  s.second = c.array<std::uint32_t>(prefix + ".list.second", s.first.size());
  const auto shifts = c.array<std::int8_t>(prefix + ".list.shifts", s.first.size() * D);
  s.shifts.resize(s.first.size());
  for (std::size_t k = 0; k < s.first.size(); ++k)
    for (int a = 0; a < D; ++a) s.shifts[k][a] = shifts[k * D + a];
}

}  // namespace detail

/// Saves the system's state and the particles (in their current order) into sections
/// PREFIX.parameters, PREFIX.particles.*, PREFIX.ledger, PREFIX.flows, PREFIX.counters,
/// PREFIX.box and, for a Verlet list, PREFIX.list.* (docs/checkpoint.md).
namespace detail {
/// A frictional system's own sections: the particles' rotation, its ledger and flows beyond
/// particle_system's, the contact histories, the walls' and the box ratio of statics.
template <class System>
void put_frictional_state(checkpoint& c, const System& sys, const typename System::particles_type& p,
                          const typename System::state_type& s, const std::string& prefix) {
  constexpr int D = System::dimension;
  using S = typename System::scalar_type;
  using contact = typename System::contact_state;
  c.put_array<S>(prefix + ".particles.angular_velocities",
                 flatten_angular<S>(p.angular_velocities()));
  c.put_array<S>(prefix + ".particles.torques", flatten_angular<S>(p.torques()));
  c.put_array<S>(prefix + ".particles.inverse_inertias", p.inverse_inertias());
  c.put_array<double>(prefix + ".friction.ledger",
                      {s.ledger.dissipated_friction, s.ledger.work_box, s.ledger.work_walls,
                       s.ledger.work_body});
  c.put_array<double>(prefix + ".friction.flows",
                      {s.flows.walls, s.flows.body, s.flows.friction, s.previous_flows.walls,
                       s.previous_flows.body, s.previous_flows.friction});
  auto pack = [](const std::vector<contact>& states) {
    std::vector<S> out(states.size() * contact::values);
    for (std::size_t k = 0; k < states.size(); ++k) states[k].save(&out[k * contact::values]);
    return out;
  };
  c.put_array<S>(prefix + ".friction.contacts", pack(s.contacts));
  std::vector<S> walls;
  std::vector<double> forces;
  for (std::size_t w = 0; w < s.walls.size(); ++w) {
    const auto packed = pack(s.walls[w]);
    walls.insert(walls.end(), packed.begin(), packed.end());
    for (int a = 0; a < D; ++a) forces.push_back(s.wall_forces[w][a]);
  }
  c.put_array<S>(prefix + ".friction.walls", walls);
  c.put_array<double>(prefix + ".friction.wall_forces", forces);
  std::vector<double> ratio(D);
  for (int a = 0; a < D; ++a) ratio[std::size_t(a)] = s.static_ratio[a];
  c.put_array<double>(prefix + ".friction.static_ratio", ratio);
  (void)sys;
}

template <class System>
void get_frictional_state(const checkpoint& c, typename System::particles_type& q,
                          typename System::state_type& s, std::size_t walls,
                          const std::string& prefix) {
  constexpr int D = System::dimension;
  constexpr std::size_t R = D == 2 ? 1 : 3;
  using S = typename System::scalar_type;
  using contact = typename System::contact_state;
  const std::size_t n = q.size();
  const auto omega = c.array<S>(prefix + ".particles.angular_velocities", n * R);
  const auto torque = c.array<S>(prefix + ".particles.torques", n * R);
  const auto inverse_inertia = c.array<S>(prefix + ".particles.inverse_inertias", n);
  require_finite_values(c, prefix + ".particles.angular_velocities", omega);
  require_finite_values(c, prefix + ".particles.torques", torque);
  require_finite_values(c, prefix + ".particles.inverse_inertias", inverse_inertia);
  for (std::size_t i = 0; i < n; ++i) {
    if constexpr (D == 2) {
      q.angular_velocities()[i] = omega[i];
      q.torques()[i] = torque[i];
    } else {
      q.angular_velocities()[i] = vector_at<S, 3>(omega, i);
      q.torques()[i] = vector_at<S, 3>(torque, i);
    }
    if (inverse_inertia[i] == S(0)) {
      q.lock_rotation(i);
    } else if (inverse_inertia[i] != q.inverse_inertias()[i]) {
      c.refuse_section(prefix + ".particles.inverse_inertias",
                       granum::detail::concat("gives particle ", q.ids()[i], " 1/I = ",
                                              inverse_inertia[i], ", neither 0 (locked) nor ",
                                              q.inverse_inertias()[i], " (its disk's or sphere's)"));
    }
  }
  const auto ledger = c.array<double>(prefix + ".friction.ledger", 4);
  const auto flows = c.array<double>(prefix + ".friction.flows", 6);
  require_finite_values(c, prefix + ".friction.ledger", ledger);
  require_finite_values(c, prefix + ".friction.flows", flows);
  s.ledger.dissipated_friction = ledger[0];
  s.ledger.work_box = ledger[1];
  s.ledger.work_walls = ledger[2];
  s.ledger.work_body = ledger[3];
  s.flows.walls = flows[0];
  s.flows.body = flows[1];
  s.flows.friction = flows[2];
  s.previous_flows.walls = flows[3];
  s.previous_flows.body = flows[4];
  s.previous_flows.friction = flows[5];
  auto unpack = [&](const std::vector<S>& values, std::size_t first, std::size_t count) {
    std::vector<contact> out(count);
    for (std::size_t k = 0; k < count; ++k) out[k].load(&values[(first + k) * contact::values]);
    return out;
  };
  const auto contacts = c.array<S>(prefix + ".friction.contacts");
  require_finite_values(c, prefix + ".friction.contacts", contacts);
  if (contacts.size() % contact::values != 0)
    c.refuse_section(prefix + ".friction.contacts",
                     granum::detail::concat("holds ", contacts.size(), " numbers, not a multiple of ",
                                            contact::values));
  s.contacts = unpack(contacts, 0, contacts.size() / contact::values);
  const std::size_t per_wall = s.prepared_for ? n : 0;
  const auto wall_values = c.array<S>(prefix + ".friction.walls", walls * per_wall * contact::values);
  require_finite_values(c, prefix + ".friction.walls", wall_values);
  const auto forces = c.array<double>(prefix + ".friction.wall_forces", walls * D);
  require_finite_values(c, prefix + ".friction.wall_forces", forces);
  s.walls.clear();
  s.wall_forces.clear();
  for (std::size_t w = 0; w < walls; ++w) {
    s.walls.push_back(unpack(wall_values, w * per_wall, per_wall));
    s.wall_forces.push_back(vector_at<double, D>(forces, w));
  }
  const auto ratio = c.array<double>(prefix + ".friction.static_ratio", D);
  for (int a = 0; a < D; ++a) s.static_ratio[a] = ratio[std::size_t(a)];
}
}  // namespace detail

template <class System>
void save_system(checkpoint& c, const System& sys, const typename System::particles_type& p,
                 const std::string& prefix = "system") {
  constexpr int D = System::dimension;
  using S = typename System::scalar_type;
  const auto s = sys.state();
  c.put_parameters(prefix + ".parameters", describe_system(sys));
  c.put_array<std::int64_t>(prefix + ".particles.ids", p.ids());
  c.put_array<double>(prefix + ".particles.positions", detail::flatten(p.positions()));
  c.put_array<S>(prefix + ".particles.velocities", detail::flatten(p.velocities()));
  c.put_array<S>(prefix + ".particles.forces", detail::flatten(p.forces()));
  c.put_array<S>(prefix + ".particles.radii", p.radii());
  c.put_array<S>(prefix + ".particles.masses", p.masses());
  c.put_array<double>(prefix + ".ledger",
                      {s.ledger.dissipated_dashpot, s.ledger.dissipated_background, s.ledger.work});
  c.put_array<double>(prefix + ".flows",
                      {s.flows.dashpot, s.flows.background, s.flows.box, s.previous_flows.dashpot,
                       s.previous_flows.background, s.previous_flows.box});
  c.put_array<std::uint64_t>(prefix + ".counters",
                             {std::uint64_t(p.size()), std::uint64_t(s.prepared_for),
                              std::uint64_t(s.flows.excessive_overlap),
                              std::uint64_t(s.previous_flows.excessive_overlap)});
  std::vector<double> box{s.box.time};
  for (const auto* v : {&s.box.lengths, &s.box.initial_lengths, &s.box.strain_rate})
    for (int a = 0; a < D; ++a) box.push_back((*v)[a]);
  c.put_array<double>(prefix + ".box", box);
  detail::put_search_state<D>(c, prefix, s.search);
  if constexpr (requires { requires System::frictional; })
    detail::put_frictional_state(c, sys, p, s, prefix);
}

/// Restores what save_system saved into sys (a freshly constructed system with the same
/// parameters) and p (replaced; in the saved order). Refuses, naming the problem, a checkpoint
/// whose system parameters differ from sys's (the first conflicting one), whose counts disagree
/// or exceed limits.max_particles, or whose values are not finite; sys and p are then unchanged.
template <class System>
void restore_system(const checkpoint& c, System& sys, typename System::particles_type& p,
                    const std::string& prefix = "system", const checkpoint_limits& limits = {}) {
  constexpr int D = System::dimension;
  using S = typename System::scalar_type;
  try {
    check_parameters(c.parameters(prefix + ".parameters"), describe_system(sys), {},
                     "system parameter");
  } catch (const granum::invalid_input& e) {
    throw invalid_input(granum::detail::concat(c.source(), ": ", e.what()));
  }
  const auto counters = c.array<std::uint64_t>(prefix + ".counters", 4);
  if (counters[0] == 0 || counters[0] > limits.max_particles)
    c.refuse_section(prefix + ".counters", granum::detail::concat("gives ", counters[0],
                                                                  " particles, not 1 to the limit ",
                                                                  limits.max_particles));
  if (counters[2] > 1 || counters[3] > 1)
    c.refuse_section(prefix + ".counters", "has an overlap flag > 1");
  const std::size_t n = std::size_t(counters[0]);
  const auto ids = c.array<std::int64_t>(prefix + ".particles.ids", n);
  const auto x = c.array<double>(prefix + ".particles.positions", n * D);
  const auto v = c.array<S>(prefix + ".particles.velocities", n * D);
  const auto f = c.array<S>(prefix + ".particles.forces", n * D);
  const auto radii = c.array<S>(prefix + ".particles.radii", n);
  const auto masses = c.array<S>(prefix + ".particles.masses", n);
  detail::require_finite_values(c, prefix + ".particles.positions", x);
  detail::require_finite_values(c, prefix + ".particles.velocities", v);
  detail::require_finite_values(c, prefix + ".particles.forces", f);
  const auto box = c.array<double>(prefix + ".box", 1 + 3 * D);
  // between list builds a particle strays at most half a skin outside [0, L) (the skin is below
  // L/2); far beyond, the minimum image of a pair would overflow its integer shift
  for (int a = 0; a < D; ++a) {
    const double length = box[1 + a];
    if (!std::isfinite(length) || !(length > 0))
      c.refuse_section(prefix + ".box", granum::detail::concat("has a box length ", length));
    for (std::size_t i = 0; i < n; ++i)
      if (!(x[i * D + a] >= -length && x[i * D + a] < 2 * length))
        c.refuse_section(
            prefix + ".particles.positions",
            granum::detail::concat("puts particle ", ids[i], " at ", x[i * D + a], " along axis ",
                                   a, ", more than a box length outside [0, ", length, ")"));
  }
  typename System::particles_type q;
  q.reserve(n);
  try {
    for (std::size_t i = 0; i < n; ++i) {
      if (ids[i] < 0) throw invalid_input(granum::detail::concat("particle id ", ids[i], " < 0"));
      if constexpr (requires { requires System::frictional; }) {
        q.add(detail::vector_at<double, D>(x, i), radii[i], masses[i],
              detail::vector_at<S, D>(v, i), q.zero_angular(), ids[i]);  // ω follows
      } else {
        q.add(detail::vector_at<double, D>(x, i), radii[i], masses[i],
              detail::vector_at<S, D>(v, i), ids[i]);
      }
      q.forces()[i] = detail::vector_at<S, D>(f, i);
    }
  } catch (const granum::invalid_input& e) {
    c.refuse_section(prefix + ".particles", e.what());
  }
  typename System::state_type s;
  const auto ledger = c.array<double>(prefix + ".ledger", 3);
  const auto flows = c.array<double>(prefix + ".flows", 6);
  detail::require_finite_values(c, prefix + ".ledger", ledger);
  detail::require_finite_values(c, prefix + ".flows", flows);
  s.ledger.dissipated_dashpot = ledger[0];
  s.ledger.dissipated_background = ledger[1];
  s.ledger.work = ledger[2];
  for (auto [f, first] : {std::pair(&s.flows, 0), std::pair(&s.previous_flows, 3)}) {
    f->dashpot = flows[std::size_t(first)];
    f->background = flows[std::size_t(first) + 1];
    f->box = flows[std::size_t(first) + 2];
  }
  s.flows.excessive_overlap = counters[2] == 1;
  s.previous_flows.excessive_overlap = counters[3] == 1;
  s.prepared_for = std::size_t(counters[1]);
  s.box.time = box[0];
  for (int a = 0; a < D; ++a) {
    s.box.lengths[a] = box[1 + a];
    s.box.initial_lengths[a] = box[1 + D + a];
    s.box.strain_rate[a] = box[1 + 2 * D + a];
  }
  detail::get_search_state<D>(c, prefix, n, s.search);
  if constexpr (requires { requires System::frictional; })
    detail::get_frictional_state<System>(c, q, s, sys.walls().size(), prefix);
  try {
    sys.restore(s, q);
  } catch (const granum::invalid_input& e) {
    throw invalid_input(granum::detail::concat(c.source(), ": ", e.what()));
  }
  p = std::move(q);
}

}  // namespace granum::io
