#include "tools/scene/json_reader.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/errors.h"

namespace voxcam::scene {

std::string describeJson(const nlohmann::json& v) {
  if (v.is_object()) return "an object";
  if (v.is_array()) return "an array";
  if (v.is_null()) return "null";
  std::string s = v.dump();
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

std::string indexPath(const std::string& path, size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

nlohmann::json readJsonFile(const std::string& path, std::string* text) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("cannot read file", SourceLocation{path});
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string s = ss.str();
  if (text) *text = s;
  try {
    return nlohmann::json::parse(s);
  } catch (const nlohmann::json::out_of_range&) {
    throw InputError("invalid JSON: a number out of range (beyond ±1.8e308)", SourceLocation{path});
  } catch (const nlohmann::json::parse_error& e) {
    int line = 1, col = 1;
    for (size_t i = 0; i + 1 < e.byte && i < s.size(); ++i) {
      if (s[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    const size_t colon = what.find("syntax error");
    throw InputError("invalid JSON: " + (colon != std::string::npos ? what.substr(colon) : what),
                     SourceLocation{path, line, col});
  }
}

JsonObject::JsonObject(const nlohmann::json& j, std::string path, std::string file)
    : j_(j), path_(std::move(path)), file_(std::move(file)) {
  if (!j_.is_object())
    throw InputError((path_.empty() ? std::string("the document") : path_) +
                         ": expected an object, got " + describeJson(j_),
                     SourceLocation{file_});
}

std::string JsonObject::pathOf(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

void JsonObject::fail(const std::string& key, const std::string& expected) const {
  std::string got = j_.contains(key) ? ", got " + describeJson(j_.at(key)) : " (missing)";
  throw InputError(pathOf(key) + ": expected " + expected + got, SourceLocation{file_});
}

const nlohmann::json& JsonObject::get(const std::string& key) {
  return j_.at(key);
}

const nlohmann::json& JsonObject::raw(const std::string& key) {
  used_.insert(key);
  if (!has(key)) fail(key, "a value");
  return get(key);
}

double JsonObject::number(const std::string& key) {
  used_.insert(key);
  if (!has(key)) fail(key, "a number");
  const auto& v = get(key);
  if (!v.is_number() || !std::isfinite(v.get<double>())) fail(key, "a finite number");
  return v.get<double>();
}

double JsonObject::number(const std::string& key, double def) {
  used_.insert(key);
  return has(key) ? number(key) : def;
}

double JsonObject::positive(const std::string& key) {
  used_.insert(key);
  const double v = number(key);
  if (!(v > 0)) fail(key, "a number > 0");
  return v;
}

double JsonObject::positive(const std::string& key, double def) {
  used_.insert(key);
  return has(key) ? positive(key) : def;
}

double JsonObject::nonNegative(const std::string& key, double def) {
  used_.insert(key);
  if (!has(key)) return def;
  const double v = number(key);
  if (!(v >= 0)) fail(key, "a number >= 0");
  return v;
}

int JsonObject::integer(const std::string& key, int def, int lo, int hi) {
  used_.insert(key);
  if (!has(key)) return def;
  const auto& v = get(key);
  const std::string want =
      "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!v.is_number_integer()) fail(key, want);
  const long long x = v.get<long long>();
  if (x < lo || x > hi) fail(key, want);
  return static_cast<int>(x);
}

bool JsonObject::boolean(const std::string& key, bool def) {
  used_.insert(key);
  if (!has(key)) return def;
  const auto& v = get(key);
  if (!v.is_boolean()) fail(key, "true or false");
  return v.get<bool>();
}

std::string JsonObject::string(const std::string& key) {
  used_.insert(key);
  if (!has(key)) fail(key, "a string");
  const auto& v = get(key);
  if (!v.is_string()) fail(key, "a string");
  return v.get<std::string>();
}

std::string JsonObject::string(const std::string& key, const std::string& def) {
  used_.insert(key);
  return has(key) ? string(key) : def;
}

std::string JsonObject::oneOf(const std::string& key, std::initializer_list<const char*> choices,
                              const std::string& def) {
  used_.insert(key);
  std::string list;
  for (const char* c : choices) list += (list.empty() ? "" : " | ") + std::string(c);
  if (!has(key)) return def;
  const auto& v = get(key);
  if (v.is_string())
    for (const char* c : choices)
      if (v.get<std::string>() == c) return c;
  fail(key, "one of " + list);
}

std::vector<std::string> JsonObject::strings(const std::string& key) {
  used_.insert(key);
  std::vector<std::string> out;
  if (!has(key)) return out;
  const auto& v = get(key);
  if (!v.is_array()) fail(key, "an array of strings");
  for (size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_string())
      throw InputError(indexPath(pathOf(key), i) + ": expected a string, got " +
                           describeJson(v[i]),
                       SourceLocation{file_});
    out.push_back(v[i].get<std::string>());
  }
  return out;
}

JsonObject JsonObject::object(const std::string& key) {
  used_.insert(key);
  if (!has(key)) fail(key, "an object");
  return JsonObject(get(key), pathOf(key), file_);
}

void JsonObject::done() const {
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (used_.count(it.key())) continue;
    std::string known;
    for (const auto& k : used_) known += (known.empty() ? "" : ", ") + k;
    throw InputError(pathOf(it.key()) + ": unknown key" +
                         (known.empty() ? std::string() : " (expected one of: " + known + ")"),
                     SourceLocation{file_});
  }
}

}  // namespace voxcam::scene
