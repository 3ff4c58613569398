// Files a client sent (a mesh and the files it refers to, a world bundle), written to a private
// temporary folder that is all the importer may read (geometry::MeshLoadOptions::allowed_roots),
// removed with everything in it however the load ends.
#pragma once

#include <set>
#include <string>

namespace insp::service {

class SentFiles {
 public:
  SentFiles();   // a new folder, only this process's user may enter
  ~SentFiles();  // removes it
  SentFiles(const SentFiles&) = delete;
  SentFiles& operator=(const SentFiles&) = delete;

  const std::string& folder() const { return folder_; }
  /// Writes `bytes` as `name` inside the folder and returns its path. `name` is a relative
  /// path (sub-folders allowed): INVALID_ARGUMENT naming it when absolute, with an empty, "."
  /// or ".." component, a component over 255 bytes, a NUL, or given twice.
  std::string Add(const std::string& name, const std::string& bytes);
  /// `text` (an error of the loader) with the folder's path taken out: files are named as the
  /// client named them.
  std::string Unfolder(const std::string& text) const;

 private:
  std::string folder_;
  std::set<std::string> names_;
};

}  // namespace insp::service
