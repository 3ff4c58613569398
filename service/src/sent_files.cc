#include "sent_files.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "dispatcher.h"

namespace insp::service {

SentFiles::SentFiles() {
  std::string name = (std::filesystem::temp_directory_path() / "inspectord-XXXXXX").string();
  if (::mkdtemp(name.data()) == nullptr)
    throw RpcError(v1::INTERNAL, "cannot create a temporary folder for the sent files");
  folder_ = name;
}

SentFiles::~SentFiles() {
  std::error_code ec;
  std::filesystem::remove_all(folder_, ec);
}

std::string SentFiles::Add(const std::string& name, const std::string& bytes) {
  const auto refuse = [&](const std::string& why) {
    std::string shown;  // the name as text a reply can carry
    for (const char c : name.substr(0, 200))
      shown += (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f)
                   ? '?'
                   : c;
    throw RpcError(v1::INVALID_ARGUMENT, "file '" + shown + "': " + why);
  };
  if (name.empty()) refuse("a file needs a name");
  if (name.find('\0') != std::string::npos) refuse("a name cannot hold a NUL byte");
  if (name.front() == '/') refuse("the name must be relative (the world file's own)");
  size_t start = 0;
  for (;;) {
    const size_t end = name.find('/', start);
    const std::string part = name.substr(start, end == std::string::npos ? end : end - start);
    if (part.empty() || part == "." || part == "..")
      refuse("every part of the name must be a file or folder name (no empty, '.' or '..')");
    if (part.size() > 255) refuse("a part of the name is longer than 255 bytes");
    if (end == std::string::npos) break;
    start = end + 1;
  }
  if (!names_.insert(name).second) refuse("sent twice");
  const std::filesystem::path path = std::filesystem::path(folder_) / name;
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) refuse("it is also the folder of another sent file");
  std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) refuse("a folder of it is also a sent file");
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw RpcError(v1::INTERNAL, "cannot write a sent file to the temporary folder");
  return path.string();
}

std::string SentFiles::Unfolder(const std::string& text) const {
  std::string out = text;
  const std::string prefix = folder_ + "/";
  for (size_t at = out.find(prefix); at != std::string::npos; at = out.find(prefix, at))
    out.erase(at, prefix.size());
  for (size_t at = out.find(folder_); at != std::string::npos; at = out.find(folder_, at))
    out.replace(at, folder_.size(), "the sent files");
  return out;
}

}  // namespace insp::service
