#include "tools/sweep/scene_path.h"

#include "core/errors.h"

namespace voxcam::sweep {

std::vector<PathStep> parseKeyPath(const std::string& path) {
  std::vector<PathStep> steps;
  auto bad = [&](const std::string& why) -> InputError {
    return InputError("\"" + path + "\": not a scene key path (" + why +
                      "; e.g. \"operations[1].stepover\", \"tools.T2\")");
  };
  size_t i = 0;
  bool needKey = true;  // at the start and after '.'
  while (i < path.size()) {
    if (path[i] == '[') {
      const size_t close = path.find(']', i);
      if (close == std::string::npos) throw bad("'[' without ']'");
      const std::string digits = path.substr(i + 1, close - i - 1);
      if (digits.empty() || digits.size() > 9 ||
          digits.find_first_not_of("0123456789") != std::string::npos)
        throw bad("the index in [] must be a number");
      if (steps.empty()) throw bad("an index needs a key before it");
      steps.emplace_back(size_t(std::stoul(digits)));
      i = close + 1;
      needKey = false;
      if (i < path.size() && path[i] != '.' && path[i] != '[') throw bad("'.' or '[' after ']'");
    } else if (path[i] == '.') {
      if (needKey) throw bad("an empty key");
      needKey = true;
      ++i;
    } else {
      if (!needKey) throw bad("'.' before a key");
      const size_t end = path.find_first_of(".[]", i);
      const std::string key = path.substr(i, end == std::string::npos ? end : end - i);
      if (end != std::string::npos && path[end] == ']') throw bad("']' without '['");
      steps.emplace_back(key);
      i = end == std::string::npos ? path.size() : end;
      needKey = false;
    }
  }
  if (steps.empty() || needKey) throw bad("an empty key");
  return steps;
}

void setAtPath(nlohmann::json& doc, const std::string& path, const nlohmann::json& value) {
  const auto steps = parseKeyPath(path);
  nlohmann::json* at = &doc;
  std::string walked;
  for (size_t s = 0; s < steps.size(); ++s) {
    const bool last = s + 1 == steps.size();
    if (const auto* key = std::get_if<std::string>(&steps[s])) {
      if (at->is_null()) *at = nlohmann::json::object();
      if (!at->is_object())
        throw InputError(path + ": " + (walked.empty() ? "the scene" : walked) +
                         " is not an object, so it has no key \"" + *key + "\"");
      walked += (walked.empty() ? "" : ".") + *key;
      at = &(*at)[*key];
    } else {
      const size_t idx = std::get<size_t>(steps[s]);
      if (!at->is_array()) throw InputError(path + ": " + walked + " is not an array in the scene");
      if (idx >= at->size())
        throw InputError(path + ": " + walked + " has " + std::to_string(at->size()) +
                         " entries, no [" + std::to_string(idx) + "]");
      walked += '[';  // piece by piece: GCC 12 -Wrestrict on "[" + string (PR 105329)
      walked += std::to_string(idx);
      walked += ']';
      at = &(*at)[idx];
    }
    if (last) *at = value;
  }
}

const nlohmann::json* findAtPath(const nlohmann::json& doc, const std::string& path) {
  const nlohmann::json* at = &doc;
  size_t i = 0;
  while (i <= path.size()) {
    const size_t dot = path.find('.', i);
    const std::string key = path.substr(i, dot == std::string::npos ? dot : dot - i);
    if (!at->is_object() || !at->contains(key)) return nullptr;
    at = &(*at)[key];
    if (dot == std::string::npos) break;
    i = dot + 1;
  }
  return at;
}

}  // namespace voxcam::sweep
