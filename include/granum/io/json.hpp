#pragma once
// A small JSON writer for run summaries: ordered objects of numbers, strings, booleans, arrays
// and nested objects. Non-finite numbers are written as null (JSON has no NaN).

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "granum/core/error.hpp"

namespace granum::io {

class json {
 public:
  json() : value_(object{}) {}
  json(double v) : value_(v) {}
  json(int v) : value_(double(v)) {}
  json(long v) : value_(double(v)) {}
  json(long long v) : value_(double(v)) {}
  json(unsigned long v) : value_(double(v)) {}
  json(unsigned long long v) : value_(double(v)) {}
  json(bool v) : value_(v) {}
  json(const char* v) : value_(std::string(v)) {}
  json(std::string v) : value_(std::move(v)) {}
  template <class T>
  json(const std::vector<T>& values) : value_(array{}) {
    for (const auto& v : values) std::get<array>(value_).emplace_back(v);
  }

  /// Adds (or replaces) a member of an object and returns it.
  json& operator[](const std::string& key) {
    auto& members = std::get<object>(value_);
    for (auto& [k, v] : members)
      if (k == key) return *v;
    members.emplace_back(key, std::make_unique<json>());
    return *members.back().second;
  }
  json& operator=(json other) {
    value_ = std::move(other.value_);
    return *this;
  }
  json(const json& other) { *this = other.copy(); }
  json(json&&) = default;

  std::string dump(int indent = 0) const {
    std::string out;
    write(out, indent, 0);
    return out;
  }
  void save(const std::string& path) const {
    const std::string temporary = path + ".part";
    {
      std::ofstream out(temporary);
      if (!out) throw run_error("cannot write '" + temporary + "'");
      out << dump(2) << '\n';
      if (!out) throw run_error("writing '" + temporary + "' failed");
    }
    if (std::rename(temporary.c_str(), path.c_str()) != 0)
      throw run_error("cannot rename '" + temporary + "'");
  }

 private:
  using object = std::vector<std::pair<std::string, std::unique_ptr<json>>>;
  using array = std::vector<json>;
  std::variant<double, bool, std::string, array, object> value_;

  json copy() const {
    json out;
    if (const auto* o = std::get_if<object>(&value_)) {
      object members;
      for (const auto& [k, v] : *o) members.emplace_back(k, std::make_unique<json>(v->copy()));
      out.value_ = std::move(members);
    } else if (const auto* a = std::get_if<array>(&value_)) {
      array items;
      for (const auto& v : *a) items.push_back(v.copy());
      out.value_ = std::move(items);
    } else if (const auto* d = std::get_if<double>(&value_)) {
      out.value_ = *d;
    } else if (const auto* b = std::get_if<bool>(&value_)) {
      out.value_ = *b;
    } else {
      out.value_ = std::get<std::string>(value_);
    }
    return out;
  }

  static void quote(std::string& out, const std::string& s) {
    out += '"';
    for (char c : s) {
      switch (c) {
        case '"':
          out += "\\\"";
          break;
        case '\\':
          out += "\\\\";
          break;
        case '\n':
          out += "\\n";
          break;
        case '\t':
          out += "\\t";
          break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            char buffer[8];
            std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
            out += buffer;
          } else {
            out += c;
          }
      }
    }
    out += '"';
  }

  void write(std::string& out, int indent, int depth) const {
    const std::string pad =
        indent ? "\n" + std::string(std::size_t(indent * (depth + 1)), ' ') : "";
    const std::string close = indent ? "\n" + std::string(std::size_t(indent * depth), ' ') : "";
    if (const auto* d = std::get_if<double>(&value_)) {
      if (!std::isfinite(*d)) {
        out += "null";
      } else {
        char buffer[32];
        std::snprintf(buffer, sizeof buffer, "%.17g", *d);
        out += buffer;
      }
    } else if (const auto* b = std::get_if<bool>(&value_)) {
      out += *b ? "true" : "false";
    } else if (const auto* s = std::get_if<std::string>(&value_)) {
      quote(out, *s);
    } else if (const auto* a = std::get_if<array>(&value_)) {
      out += '[';
      for (std::size_t i = 0; i < a->size(); ++i) {
        out += i ? "," : "";
        out += pad;
        (*a)[i].write(out, indent, depth + 1);
      }
      out += a->empty() ? "" : close;
      out += ']';
    } else {
      const auto& o = std::get<object>(value_);
      out += '{';
      for (std::size_t i = 0; i < o.size(); ++i) {
        out += i ? "," : "";
        out += pad;
        quote(out, o[i].first);
        out += indent ? ": " : ":";
        o[i].second->write(out, indent, depth + 1);
      }
      out += o.empty() ? "" : close;
      out += '}';
    }
  }
};

}  // namespace granum::io
