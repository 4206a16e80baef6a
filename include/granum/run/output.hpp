#pragma once
// The output files of a run, in one directory: the observers open their files here, and the
// directory flushes them and reports how many bytes each holds, so that a checkpoint can record
// the lengths and a restart can cut every file back to them (after a checkpoint the run may have
// written more rows, which the resumed run writes again).
//
//   output_directory out("run");                  // a new run: files created with headers
//   output_directory out("run", saved_lengths);   // a resumed one: each file opened at its
//                                                      // recorded length, the rest cut off
//   std::ostream& trace = out.open("trace.csv", "step,time,...\n");
//   out.lengths();                                     // flushes; {name, bytes} of every file

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "granum/core/error.hpp"

namespace granum {

/// A file of the directory and its length [bytes].
struct output_length {
  std::string name;
  std::uintmax_t bytes = 0;
};

class output_directory {
 public:
  /// A new run: creates the directory; open() creates files and writes their headers.
  explicit output_directory(std::filesystem::path dir) : dir_(std::move(dir)) {
    std::filesystem::create_directories(dir_);
  }
  /// A resumed run: open() of a file named in `resume` cuts it to its recorded length and appends.
  output_directory(std::filesystem::path dir, std::vector<output_length> resume)
      : dir_(std::move(dir)), resume_(std::move(resume)), resuming_(true) {}

  output_directory(const output_directory&) = delete;
  output_directory& operator=(const output_directory&) = delete;

  const std::filesystem::path& path() const noexcept { return dir_; }
  bool resuming() const noexcept { return resuming_; }

  /// The stream of file `name`: new (with `header`), or cut back to its recorded length.
  std::ostream& open(const std::string& name, std::string_view header = {}) {
    const auto path = dir_ / name;
    auto f = std::make_unique<file>();
    f->name = name;
    if (resuming_) {
      const output_length* recorded = nullptr;
      for (const auto& r : resume_)
        if (r.name == name) recorded = &r;
      if (!recorded) {
        throw run_error(granum::detail::concat("resuming: no recorded length for ", path.string()));
      }
      std::error_code ec;
      const auto size = std::filesystem::file_size(path, ec);
      if (ec || size < recorded->bytes) {
        throw run_error(granum::detail::concat("resuming: ", path.string(), " holds ",
                                               ec ? 0 : size, " bytes, fewer than the ",
                                               recorded->bytes, " recorded"));
      }
      std::filesystem::resize_file(path, recorded->bytes);
      f->stream.open(path, std::ios::binary | std::ios::app);
    } else {
      f->stream.open(path, std::ios::binary | std::ios::trunc);
      f->stream << header;
    }
    if (!f->stream) throw run_error("cannot write " + path.string());
    files_.push_back(std::move(f));
    return files_.back()->stream;
  }

  void flush() {
    for (auto& f : files_) f->stream.flush();
  }

  /// Flushes every file and returns its length, in the order the files were opened.
  std::vector<output_length> lengths() {
    flush();
    std::vector<output_length> out;
    for (auto& f : files_) {
      check(*f);
      out.push_back({f->name, std::filesystem::file_size(dir_ / f->name)});
    }
    return out;
  }

  /// Closes every file; throws when one of them could not be written.
  void close() {
    for (auto& f : files_) {
      if (f->stream.is_open()) f->stream.close();
      check(*f);
    }
  }

 private:
  struct file {
    std::string name;
    std::ofstream stream;
  };
  void check(const file& f) const {
    if (f.stream.fail()) {
      throw run_error("writing " + (dir_ / f.name).string() + " failed");
    }
  }

  std::filesystem::path dir_;
  std::vector<output_length> resume_;
  bool resuming_ = false;
  std::vector<std::unique_ptr<file>> files_;
};

}  // namespace granum
