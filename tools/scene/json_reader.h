#pragma once
// Checked reading of JSON documents (scenes, specs): every value is read through a JsonObject that
// knows its key path ("operations[1].stepover"), so a bad value is one InputError naming the path,
// what was expected and what was found, and done() rejects keys nobody asked for (typos must not
// be silently ignored by a verification tool).
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace voxcam::scene {

class JsonObject {
 public:
  // Throws InputError when `j` is not an object. `path` is the key path of `j` ("" for the root);
  // `file` goes into the error's location.
  JsonObject(const nlohmann::json& j, std::string path, std::string file);

  bool has(const std::string& key) const { return j_.contains(key); }
  std::string pathOf(const std::string& key) const;
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }

  // Required (no default) or optional (default) values. Numbers must be finite.
  double number(const std::string& key);
  double number(const std::string& key, double def);
  double positive(const std::string& key);  // > 0
  double positive(const std::string& key, double def);
  double nonNegative(const std::string& key, double def);
  int integer(const std::string& key, int def, int lo, int hi);
  bool boolean(const std::string& key, bool def);
  std::string string(const std::string& key);
  std::string string(const std::string& key, const std::string& def);
  std::string oneOf(const std::string& key, std::initializer_list<const char*> choices,
                    const std::string& def);
  std::vector<std::string> strings(const std::string& key);  // array of strings; [] if absent
  JsonObject object(const std::string& key);
  // The raw value (marked as used); throws when absent.
  const nlohmann::json& raw(const std::string& key);

  // Throws InputError for the first key that was never read.
  void done() const;
  [[noreturn]] void fail(const std::string& key, const std::string& expected) const;

 private:
  const nlohmann::json& get(const std::string& key);  // key must be present
  const nlohmann::json& j_;
  std::string path_, file_;
  std::set<std::string> used_;  // every key asked for, present or not: the known keys
};

// Reads and parses a JSON file. Throws InputError: unreadable file, invalid JSON with line:col,
// numbers beyond double range. `text` (optional) receives the file's contents.
nlohmann::json readJsonFile(const std::string& path, std::string* text = nullptr);

// Short rendering of a JSON value for messages ("\"abc\"", "12", "an object").
std::string describeJson(const nlohmann::json& v);
// Key path of element i of the array at `path`: "operations[1]".
std::string indexPath(const std::string& path, size_t i);

}  // namespace voxcam::scene
