#pragma once
/// JSON helpers: reading files with errors that name the file, and typed field access whose errors
/// name the file and the field path ("kits/fruits.json: objects[2].height_mm: must be > 0, got -1").

#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace form2fit {

using Json = nlohmann::json;

/// Parses a JSON file. @throws InputError "PATH: cannot open" or "PATH: line L: parse error ...".
Json ReadJsonFile(const std::filesystem::path& path);

/// Writes JSON atomically (temporary file + rename), pretty-printed with 2 spaces.
void WriteJsonFile(const std::filesystem::path& path, const Json& json);

/// Writes bytes atomically: `path.tmp` is written, closed and renamed over `path`. Not fsynced:
/// atomic against a killed process, not against a power cut.
/// @throws WriteError "PATH.tmp: write failed: No space left on device (the file system is
/// full)" and the like, with `path.tmp` removed and `path` untouched.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& bytes);

/// A view of one JSON object with its location, for field-by-field validation.
/// Errors: "CONTEXT: FIELD: PROBLEM".
class JsonField {
 public:
  JsonField(const Json& json, std::string context, std::string path)
      : json_(json), context_(std::move(context)), path_(std::move(path)) {}

  const Json& json() const { return json_; }
  const std::string& path() const { return path_; }
  const std::string& context() const { return context_; }
  bool Has(const std::string& key) const { return json_.is_object() && json_.contains(key); }
  JsonField At(const std::string& key) const;  ///< @throws InputError if missing.
  JsonField At(size_t index) const;            ///< @throws InputError if out of range.
  size_t size() const { return json_.size(); }

  double Number() const;       ///< @throws InputError if not a number or not finite.
  double NumberIn(double lo, double hi) const;  ///< also checks lo <= value <= hi.
  int Integer() const;
  std::string String() const;
  bool Bool() const;
  void ExpectArray(size_t min_size = 0) const;
  void ExpectObject() const;

  /// Throws InputError "CONTEXT: FIELD: PROBLEM".
  [[noreturn]] void Fail(const std::string& problem) const;
  /// "CONTEXT: FIELD" for messages.
  std::string Where() const;

 private:
  const Json& json_;
  std::string context_;
  std::string path_;
};

}  // namespace form2fit
