#include "insp/geometry/mesh_io.h"
#include "insp/geometry/point_cloud.h"

#include "mesh_io_internal.h"
#include "text_internal.h"

#include <assimp/BaseImporter.h>
#include <assimp/DefaultIOSystem.h>
#include <assimp/commonMetaData.h>
#include <assimp/config.h>
#include <assimp/importerdesc.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <algorithm>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <unordered_map>

#include <fcntl.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace insp::geometry {
namespace {

using internal::Extension;
using internal::Lower;

// An axis of the scene the importer hands over, with its sign: the one that points up.
struct SceneUp {
  int axis = 2;  // 0 x, 1 y, 2 z
  int sign = 1;  // +1 or -1
};

SceneUp FromUpAxis(UpAxis up) {
  switch (up) {
    case UpAxis::kX:
      return {0, 1};
    case UpAxis::kY:
      return {1, 1};
    default:
      return {2, 1};
  }
}

// Rotation taking the scene's up axis to ENU +Z (a proper rotation: handedness is kept).
// `p_scene` is in the importer's frame, the result in ours.
Vec3 ToZUp(const Vec3& p_scene, SceneUp up) {
  const Vec3& p = p_scene;
  switch ((up.axis + 1) * up.sign) {
    case 1:  // -90 deg about y: +x up
      return Vec3(-p.z(), p.y(), p.x());
    case -1:  // +90 deg about y: -x up
      return Vec3(p.z(), p.y(), -p.x());
    case 2:  // +90 deg about x: +y up (glTF, assimp's Collada)
      return Vec3(p.x(), -p.z(), p.y());
    case -2:  // -90 deg about x: -y up
      return Vec3(p.x(), p.z(), -p.y());
    case -3:  // 180 deg about x: -z up
      return Vec3(p.x(), -p.y(), -p.z());
    default:  // +z up
      return p;
  }
}

// The weld grid's cell index of coordinate c. A point far from the others relative to the
// tolerance (a vertex no face uses, a tiny mesh far from the origin) gives a quotient beyond
// int64: it is clamped, with room for the neighbour offsets, so the conversion is defined
// (found by fuzz/fuzz_mesh). Clamped points share a cell; the distance test still decides.
int64_t Cell(double c, double tolerance) {
  const double q = std::floor(c / tolerance);
  return static_cast<int64_t>(std::isnan(q) ? 0.0 : std::clamp(q, -4e18, 4e18));
}

// Welds vertices closer than `tolerance` by snapping to a grid and checking neighbour cells.
std::vector<int> WeldVertices(const std::vector<Vec3>& points, double tolerance,
                              std::vector<Vec3>* welded) {
  std::vector<int> remap(points.size());
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) {  // nothing to weld (or a box of inf)
    *welded = points;
    for (size_t i = 0; i < points.size(); ++i) remap[i] = static_cast<int>(i);
    return remap;
  }
  struct KeyHash {
    size_t operator()(const std::array<int64_t, 3>& k) const {
      uint64_t h = 1469598103934665603ull;
      for (int64_t v : k) h = (h ^ static_cast<uint64_t>(v)) * 1099511628211ull;
      return static_cast<size_t>(h);
    }
  };
  std::unordered_map<std::array<int64_t, 3>, std::vector<int>, KeyHash> cells;
  welded->clear();
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec3& p = points[i];
    const std::array<int64_t, 3> key = {Cell(p.x(), tolerance), Cell(p.y(), tolerance),
                                        Cell(p.z(), tolerance)};
    int found = -1;
    for (int dx = -1; dx <= 1 && found < 0; ++dx) {
      for (int dy = -1; dy <= 1 && found < 0; ++dy) {
        for (int dz = -1; dz <= 1 && found < 0; ++dz) {
          auto it = cells.find({key[0] + dx, key[1] + dy, key[2] + dz});
          if (it == cells.end()) continue;
          for (int w : it->second) {
            if (((*welded)[static_cast<size_t>(w)] - p).norm() <= tolerance) {
              found = w;
              break;
            }
          }
        }
      }
    }
    if (found < 0) {
      found = static_cast<int>(welded->size());
      welded->push_back(p);
      cells[key].push_back(found);
    }
    remap[i] = found;
  }
  return remap;
}

void CollectNode(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                 std::vector<std::pair<unsigned, aiMatrix4x4>>* instances) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  for (unsigned i = 0; i < node.mNumMeshes; ++i) instances->push_back({node.mMeshes[i], transform});
  for (unsigned i = 0; i < node.mNumChildren; ++i) {
    CollectNode(scene, *node.mChildren[i], transform, instances);
  }
}

}  // namespace

bool MeshLoadOptions::IsValid(std::string* why) const {
  if (!std::isfinite(unit_scale) || unit_scale <= 0.0) {
    *why = "unit_scale (" + std::to_string(unit_scale) + ") must be a finite number > 0";
    return false;
  }
  if (!std::isfinite(weld_tolerance) || weld_tolerance < 0.0 || weld_tolerance > 0.01) {
    *why = "weld_tolerance (" + std::to_string(weld_tolerance) + ") must be in [0, 0.01]";
    return false;
  }
  if (import_memory_limit_mb < 64) {
    *why = "import_memory_limit_mb (" + std::to_string(import_memory_limit_mb) + ") must be >= 64";
    return false;
  }
  if (!std::isfinite(import_timeout_s) || import_timeout_s <= 0.0) {
    *why = "import_timeout_s (" + std::to_string(import_timeout_s) + ") must be > 0";
    return false;
  }
  return true;
}

double ParseUnitScale(const std::string& text) {
  const std::string t = Lower(text);
  if (t == "m" || t == "metre" || t == "meter" || t == "metres" || t == "meters") return 1.0;
  if (t == "cm") return 0.01;
  if (t == "mm") return 0.001;
  if (t == "in" || t == "inch") return 0.0254;
  if (t == "ft" || t == "foot" || t == "feet") return 0.3048;
  size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(t, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != t.size() || t.empty() || !std::isfinite(value) || value <= 0.0) {
    throw std::invalid_argument("unknown unit '" + text +
                                "' (use m, cm, mm, in, ft or a positive number of metres)");
  }
  return value;
}

UpAxis ParseUpAxis(const std::string& text) {
  const std::string t = Lower(text);
  if (t == "auto") return UpAxis::kAuto;
  if (t == "x") return UpAxis::kX;
  if (t == "y") return UpAxis::kY;
  if (t == "z") return UpAxis::kZ;
  throw std::invalid_argument("unknown up axis '" + text + "' (use auto, x, y or z)");
}

namespace {

// What the importer hands over: transformed points, triangles and counts, before welding.
struct RawSoup {
  std::vector<Vec3> points;
  std::vector<Face> faces;
  MeshReadStats stats;
  std::vector<std::string> referenced_files;
  std::vector<Vec3> cloud_points;  // a point cloud's input points (the faces reconstructed)
};

// What reads a file into a soup: assimp's import, or a point cloud's reconstruction.
using Importer = RawSoup (*)(const std::string& path, const MeshLoadOptions& options);

// `path` made absolute with symlinks and `..` resolved (as far as it exists).
std::filesystem::path Resolved(const std::string& path) {
  std::error_code ec;
  std::filesystem::path p = std::filesystem::weakly_canonical(std::filesystem::absolute(path), ec);
  return ec ? std::filesystem::absolute(path).lexically_normal() : p;
}

bool InsideOneOf(const std::filesystem::path& file, const std::vector<std::string>& roots) {
  for (const std::string& root : roots) {
    const std::filesystem::path r = Resolved(root);
    const auto [in_root, in_file] = std::mismatch(r.begin(), r.end(), file.begin(), file.end());
    if (in_root == r.end() || (std::next(in_root) == r.end() && in_root->empty())) return true;
  }
  return false;
}

// The files assimp reads through this: it records what it opened and, with allowed roots,
// opens nothing outside them (nor answers whether such a file exists: no existence oracle).
class ConfinedIOSystem : public Assimp::DefaultIOSystem {
 public:
  ConfinedIOSystem(std::string mesh, std::vector<std::string> roots)
      : mesh_(Resolved(mesh)), roots_(std::move(roots)) {}

  bool Exists(const char* file) const override {
    return Allowed(file) && Assimp::DefaultIOSystem::Exists(file);
  }
  Assimp::IOStream* Open(const char* file, const char* mode) override {
    if (mode == nullptr || std::strchr(mode, 'w') || std::strchr(mode, 'a') ||
        std::strchr(mode, '+') || !Allowed(file))
      return nullptr;
    Assimp::IOStream* stream = Assimp::DefaultIOSystem::Open(file, mode);
    const std::string resolved = Resolved(file).string();
    if (stream && resolved != mesh_.string() &&
        std::find(opened_.begin(), opened_.end(), resolved) == opened_.end())
      opened_.push_back(resolved);
    return stream;
  }
  const std::vector<std::string>& opened() const { return opened_; }
  const std::vector<std::string>& refused() const { return refused_; }

 private:
  bool Allowed(const char* file) const {
    if (file == nullptr) return false;
    if (roots_.empty() || InsideOneOf(Resolved(file), roots_)) return true;
    if (std::find(refused_.begin(), refused_.end(), file) == refused_.end())
      refused_.emplace_back(file);
    return false;
  }

  std::filesystem::path mesh_;
  std::vector<std::string> roots_;
  std::vector<std::string> opened_;
  mutable std::vector<std::string> refused_;
};

std::string FolderList(const std::vector<std::string>& roots) {
  std::string list;
  for (const std::string& r : roots) list += (list.empty() ? "" : ", ") + r;
  return list;
}

// The importer that read the file, as assimp names it ("Collada Importer", "glTF2 Importer").
std::string ImporterName(const Assimp::Importer& importer, const aiScene& scene) {
  aiString name;
  if (scene.mMetaData != nullptr && scene.mMetaData->Get(AI_METADATA_SOURCE_FORMAT, name)) {
    return name.C_Str();
  }
  const int index = importer.GetPropertyInteger("importerIndex", -1);
  const aiImporterDesc* desc =
      index >= 0 ? importer.GetImporterInfo(static_cast<size_t>(index)) : nullptr;
  return desc != nullptr ? desc->mName : "";
}

// The up axis the file declares, in the frame of the scene assimp hands over (`--up-axis auto`),
// decided by the importer that read it, not by the file's name:
//  - Collada: assimp 5.2 turns the declared <up_axis> (X_UP, Y_UP, Z_UP) into +Y up through the
//    root transform (AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION unset), so the scene is +Y up.
//  - FBX: assimp keeps the file's axes and reports GlobalSettings' UpAxis (0 x, 1 y, 2 z) and
//    UpAxisSign in the scene metadata; FBX's default is +Y.
//  - glTF 1 and 2: +Y up by the specification; assimp keeps it.
//  - the rest (STL, OBJ, PLY, OFF, ...) declares nothing: +Z up, the CAD and ENU convention.
SceneUp DeclaredUp(const std::string& path, const Assimp::Importer& importer,
                   const aiScene& scene) {
  const std::string name = ImporterName(importer, scene);
  if (name == "Collada Importer") return {1, 1};
  if (name == "glTF2 Importer" || name == "glTF Importer") return {1, 1};
  if (name == "Autodesk FBX Importer") {
    int32_t axis = 1, sign = 1;
    if (scene.mMetaData != nullptr) {
      scene.mMetaData->Get("UpAxis", axis);
      scene.mMetaData->Get("UpAxisSign", sign);
    }
    if (axis < 0 || axis > 2 || (sign != 1 && sign != -1)) {
      throw MeshLoadError(path + ": the FBX file declares an invalid up axis (UpAxis " +
                          std::to_string(axis) + ", UpAxisSign " + std::to_string(sign) +
                          "); give --up-axis x, y or z");
    }
    return {axis, sign};
  }
  return {2, 1};
}

// Points and lines carry no surface: the importer drops them. An explicit up axis is about the
// file's own coordinates: keep assimp from turning a Collada file's declared up axis into +Y
// first. Set on every read (a reused importer keeps its properties).
void Configure(Assimp::Importer* importer, const MeshLoadOptions& options) {
  importer->SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                               aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  importer->SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION,
                            options.up_axis != UpAxis::kAuto);
}

constexpr unsigned kImportSteps = aiProcess_Triangulate | aiProcess_SortByPType;

// Why the importer returned no scene for `path` (a file of format `extension`).
[[noreturn]] void ThrowReadFailure(const std::string& path, const std::string& extension,
                                   const Assimp::Importer& importer,
                                   const MeshLoadOptions& options) {
  const std::string error = importer.GetErrorString();
  if (error.find("bad_alloc") != std::string::npos) {
    throw MeshLoadError(path + ": reading needs more than the importer's memory limit (" +
                        std::to_string(options.import_memory_limit_mb) +
                        " MB): the file is malformed or too large");
  }
  if (!importer.IsExtensionSupported(extension)) {
    throw MeshLoadError(path + ": unknown mesh format '" + extension + "' (" + error + ")");
  }
  throw MeshLoadError(path + ": cannot be read: " + error);
}

// The scene's meshes as one soup: node transforms baked, up axis and units applied; checked
// for non-finite coordinates and out-of-range indices. Errors name `path`.
RawSoup SoupFromScene(const std::string& path, const Assimp::Importer& importer,
                      const aiScene* scene, const MeshLoadOptions& options) {
  if (scene->mRootNode == nullptr || scene->mNumMeshes == 0) {
    throw MeshLoadError(path + ": the file contains no mesh");
  }
  const SceneUp up = options.up_axis == UpAxis::kAuto ? DeclaredUp(path, importer, *scene)
                                                      : FromUpAxis(options.up_axis);
  std::vector<std::pair<unsigned, aiMatrix4x4>> instances;
  CollectNode(*scene, *scene->mRootNode, aiMatrix4x4(), &instances);

  RawSoup soup;
  for (const auto& [mesh_index, transform] : instances) {
    if (mesh_index >= scene->mNumMeshes) continue;
    const aiMesh& mesh = *scene->mMeshes[mesh_index];
    ++soup.stats.sub_meshes;
    const int base = static_cast<int>(soup.points.size());
    // A mirroring instance transform flips the winding; undo that so normals stay outward.
    const bool mirrored = transform.Determinant() < 0.0f;
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D p = transform * mesh.mVertices[v];
      const Vec3 q(p.x, p.y, p.z);
      if (!IsFinite(q)) {
        throw MeshLoadError(path + ": vertex " + std::to_string(v) + " of sub-mesh " +
                            std::to_string(mesh_index) + " has a non-finite coordinate " +
                            ToString(q));
      }
      soup.points.push_back(ToZUp(q, up) * options.unit_scale);
    }
    soup.stats.input_vertices += static_cast<int>(mesh.mNumVertices);
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) {
        ++soup.stats.skipped_primitives;
        continue;
      }
      Face tri;
      for (int k = 0; k < 3; ++k) {
        const unsigned idx = face.mIndices[k];
        if (idx >= mesh.mNumVertices) {
          throw MeshLoadError(path + ": face " + std::to_string(f) + " of sub-mesh " +
                              std::to_string(mesh_index) + " refers to vertex " +
                              std::to_string(idx) + " of " + std::to_string(mesh.mNumVertices));
        }
        tri[static_cast<size_t>(k)] = base + static_cast<int>(idx);
      }
      if (mirrored) std::swap(tri[1], tri[2]);
      soup.faces.push_back(tri);
    }
  }
  if (soup.faces.empty()) throw MeshLoadError(path + ": the file contains no triangles (no faces)");
  soup.stats.input_faces = static_cast<int>(soup.faces.size());
  return soup;
}

RawSoup ImportWithAssimp(const std::string& path, const MeshLoadOptions& options) {
  Assimp::Importer importer;
  Configure(&importer, options);
  auto* io = new ConfinedIOSystem(path, options.allowed_roots);
  importer.SetIOHandler(io);  // the importer owns it from here
  const aiScene* scene = importer.ReadFile(path, kImportSteps);
  if (!io->refused().empty()) {
    throw MeshAccessError(path + ": refers to '" + io->refused().front() +
                          "', outside the folders it may read from (" +
                          FolderList(options.allowed_roots) + ")");
  }
  if (scene == nullptr) ThrowReadFailure(path, Extension(path), importer, options);
  RawSoup soup = SoupFromScene(path, importer, scene, options);
  soup.referenced_files = io->opened();
  return soup;
}

// --- Running the importer in a child process -------------------------------------------
// assimp (as packaged) aborts on some malformed files (ai_assert) and its parsers are not
// hardened against hostile input; a crash or hang there must not take the caller down.

void WriteAll(int fd, const void* data, size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n <= 0) {
      if (n < 0 && errno == EINTR) continue;
      return;
    }
    p += n;
    size -= static_cast<size_t>(n);
  }
}

template <typename T>
void WriteValue(int fd, const T& value) {
  WriteAll(fd, &value, sizeof(T));
}

[[noreturn]] void ChildImport(int fd, const std::string& path, const MeshLoadOptions& options,
                              Importer import) {
  const int devnull = ::open("/dev/null", O_WRONLY);
  if (devnull >= 0) ::dup2(devnull, STDERR_FILENO);  // assimp's assert messages
  // A header that claims billions of vertices must fail fast, not exhaust the machine. The
  // child inherits the parent's address space, so the limit is on top of what it has now.
  rlim_t current = 0;
  if (FILE* statm = std::fopen("/proc/self/statm", "r")) {
    unsigned long pages = 0;
    if (std::fscanf(statm, "%lu", &pages) == 1)
      current = static_cast<rlim_t>(pages) * ::sysconf(_SC_PAGESIZE);
    std::fclose(statm);
  }
  const rlim_t limit = current + (static_cast<rlim_t>(options.import_memory_limit_mb) << 20);
  const rlimit as_limit{limit, limit};
  ::setrlimit(RLIMIT_AS, &as_limit);
  uint8_t status = 0;
  std::string message;
  RawSoup soup;
  try {
    soup = import(path, options);
  } catch (const std::bad_alloc&) {
    status = 1;
    message = path + ": reading needs more than the importer's memory limit (" +
              std::to_string(options.import_memory_limit_mb) +
              " MB): the file is malformed or too large";
  } catch (const MeshAccessError& e) {
    status = 2;
    message = e.what();
  } catch (const std::exception& e) {
    status = 1;
    message = e.what();
  }
  WriteValue(fd, status);
  if (status != 0) {
    WriteValue(fd, static_cast<uint64_t>(message.size()));
    WriteAll(fd, message.data(), message.size());
  } else {
    WriteValue(fd, static_cast<uint64_t>(soup.points.size()));
    for (const Vec3& p : soup.points) WriteAll(fd, p.data(), 3 * sizeof(double));
    WriteValue(fd, static_cast<uint64_t>(soup.faces.size()));
    WriteAll(fd, soup.faces.data(), soup.faces.size() * sizeof(Face));
    WriteValue(fd, soup.stats);
    WriteValue(fd, static_cast<uint64_t>(soup.referenced_files.size()));
    for (const std::string& file : soup.referenced_files) {
      WriteValue(fd, static_cast<uint64_t>(file.size()));
      WriteAll(fd, file.data(), file.size());
    }
    WriteValue(fd, static_cast<uint64_t>(soup.cloud_points.size()));
    for (const Vec3& p : soup.cloud_points) WriteAll(fd, p.data(), 3 * sizeof(double));
  }
  ::close(fd);
  ::_exit(0);
}

class Reader {
 public:
  explicit Reader(const std::string& bytes) : bytes_(bytes) {}
  size_t Left() const { return bytes_.size() - pos_; }
  /// A count of `item_size`-byte items that must fit in what is left.
  size_t Count(size_t item_size) {
    const uint64_t n = Value<uint64_t>();
    if (n > Left() / item_size) throw std::runtime_error("bad count");
    return static_cast<size_t>(n);
  }
  template <typename T>
  T Value() {
    T v;
    Copy(&v, sizeof(T));
    return v;
  }
  void Copy(void* out, size_t n) {
    if (pos_ + n > bytes_.size()) throw std::runtime_error("truncated");
    std::memcpy(out, bytes_.data() + pos_, n);
    pos_ += n;
  }

 private:
  const std::string& bytes_;
  size_t pos_ = 0;
};

// The cloud import helper (insp-import, RunCloudImportHelper) reads the file open as its fd 3
// under this name and writes to its fd 4: its arguments are the same whatever the file's name
// and this process's descriptors, and so is all it allocates (CGAL's advancing front orders
// tied candidates by address: a path of another length gave another surface).
constexpr const char* kHelperInput = "/dev/fd/3";
constexpr int kHelperInputFd = 3, kHelperOutputFd = 4;

// Its arguments: the format (the name has no extension) and the options ImportCloud and
// ChildImport use, the scale exact.
std::vector<std::string> CloudHelperArguments(const std::string& helper, const std::string& path,
                                              const MeshLoadOptions& options) {
  // Exact and whatever the locale: hexadecimal digits of the double (std::from_chars reads it).
  char scale[64];
  const std::to_chars_result hex =
      std::to_chars(scale, scale + sizeof scale - 1, options.unit_scale, std::chars_format::hex);
  *hex.ptr = '\0';
  return {helper,
          "--cloud",
          std::to_string(kHelperOutputFd),
          kHelperInput,
          Extension(path).substr(1),  // lower-case, as IsPointCloudFile takes it
          scale,
          std::to_string(static_cast<int>(options.up_axis)),
          std::to_string(options.import_memory_limit_mb)};
}

// In the forked child: the cloud file as fd 3 and the pipe as fd 4, then the helper. Only
// async-signal-safe calls (fcntl, dup2, execv); false when one failed (the exec's failure
// included), with *out the pipe's descriptor to write to instead.
bool ExecCloudHelper(int input, int* out, char* const* argv) {
  // Above the two numbers first, so that moving one cannot close the other.
  const int in_high = ::fcntl(input, F_DUPFD, 10);
  const int out_high = ::fcntl(*out, F_DUPFD, 10);
  if (in_high < 0 || out_high < 0) return false;
  *out = out_high;
  if (::dup2(in_high, kHelperInputFd) < 0 || ::dup2(out_high, kHelperOutputFd) < 0) return false;
  ::execv(argv[0], argv);
  return false;
}

// `import` in a child process with the options' time and memory limits: its crash, hang or
// exhaustion is a MeshLoadError naming `what` did it. With `helper` (a program's path), the
// child execs it to import the cloud (CloudHelperArguments) in a fresh process: what the
// import allocates then does not depend on what this process did before (CGAL's advancing
// front orders its tied candidates by address). If the exec fails, the forked child imports.
RawSoup ImportIsolated(const std::string& path, const MeshLoadOptions& options, Importer import,
                       const char* what, const std::string& helper = {}) {
  int fds[2];
  // Close-on-exec keeps concurrent imports from holding each other's pipes open.
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw std::runtime_error("cannot create a pipe for the mesh importer");
  // Made before the fork: between a fork and an exec only async-signal-safe calls are made.
  // (The file opened here for the helper; when it cannot be, the forked child reads it and
  // says why.)
  const int input = helper.empty() ? -1 : ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  std::vector<std::string> arguments;
  std::vector<char*> argv;
  try {
    if (input >= 0) arguments = CloudHelperArguments(helper, path, options);
    for (const std::string& a : arguments) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
  } catch (...) {
    ::close(fds[0]);
    ::close(fds[1]);
    if (input >= 0) ::close(input);
    throw;
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    if (input >= 0) ::close(input);
    throw std::runtime_error("cannot start the mesh importer process");
  }
  if (pid == 0) {
    ::close(fds[0]);
    int out = fds[1];
    if (!arguments.empty()) ExecCloudHelper(input, &out, argv.data());
    ChildImport(out, path, options, import);
  }
  if (input >= 0) ::close(input);
  ::close(fds[1]);
  std::string bytes;
  // Whatever happens while reading, the child is stopped and reaped (no zombie, no leak).
  struct ChildGuard {
    pid_t pid;
    int fd;
    bool done = false;
    ~ChildGuard() {
      if (done) return;
      ::close(fd);
      ::kill(pid, SIGKILL);
      while (::waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {
      }
    }
  } guard{pid, fds[0]};
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(options.import_timeout_s);
  bool timed_out = false;
  char buffer[1 << 16];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    pollfd pfd{fds[0], POLLIN, 0};
    const int ready = ::poll(&pfd, 1, static_cast<int>(std::min<int64_t>(left.count(), 1000)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;
    const ssize_t n = ::read(fds[0], buffer, sizeof(buffer));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    bytes.append(buffer, static_cast<size_t>(n));
  }
  guard.done = true;
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    std::ostringstream seconds;
    seconds << options.import_timeout_s;
    throw MeshLoadError(path + ": reading took longer than " + seconds.str() +
                        " s and was stopped");
  }
  if (WIFSIGNALED(wstatus)) {
    const int sig = WTERMSIG(wstatus);
    throw MeshLoadError(path + ": " + what + " crashed on this file (signal " +
                        std::to_string(sig) +
                        (sig == SIGABRT   ? ", aborted"
                         : sig == SIGSEGV ? ", segmentation fault"
                                          : "") +
                        "): the file is malformed or uses a feature it cannot read");
  }
  try {
    Reader in(bytes);
    if (const uint8_t status = in.Value<uint8_t>(); status != 0) {
      std::string message(in.Count(1), '\0');
      in.Copy(message.data(), message.size());
      if (!arguments.empty()) {  // the helper's messages name the file as it read it
        for (size_t at = 0; (at = message.find(kHelperInput, at)) != std::string::npos;
             at += path.size())
          message.replace(at, std::strlen(kHelperInput), path);
      }
      if (status == 2) throw MeshAccessError(message);
      throw MeshLoadError(message);
    }
    RawSoup soup;
    soup.points.resize(in.Count(3 * sizeof(double)));
    for (Vec3& p : soup.points) in.Copy(p.data(), 3 * sizeof(double));
    soup.faces.resize(in.Count(sizeof(Face)));
    in.Copy(soup.faces.data(), soup.faces.size() * sizeof(Face));
    soup.stats = in.Value<MeshReadStats>();
    soup.referenced_files.resize(in.Count(sizeof(uint64_t)));
    for (std::string& file : soup.referenced_files) {
      file.resize(in.Count(1));
      in.Copy(file.data(), file.size());
    }
    soup.cloud_points.resize(in.Count(3 * sizeof(double)));
    for (Vec3& p : soup.cloud_points) in.Copy(p.data(), 3 * sizeof(double));
    return soup;
  } catch (const std::runtime_error& e) {
    if (dynamic_cast<const MeshLoadError*>(&e)) throw;
    if (!arguments.empty() && bytes.empty()) {  // it answered nothing: it could not start or work
      throw MeshLoadError(path + ": " + what + " did not answer: its program " + helper +
                          " exited with status " + std::to_string(WEXITSTATUS(wstatus)) +
                          " (an insp-import from another build, or a library it lacks?)");
    }
    throw MeshLoadError(path + ": " + what + " stopped before finishing (exit status " +
                        std::to_string(WEXITSTATUS(wstatus)) + ")");
  }
}

// The soup welded (vertices closer than the weld tolerance merged) and compacted.
MeshReadResult Welded(RawSoup raw, const MeshLoadOptions& options) {
  MeshReadResult result;
  result.stats = raw.stats;
  result.referenced_files = std::move(raw.referenced_files);
  Box box;
  for (const Face& f : raw.faces) {
    for (int v : f) box.Extend(raw.points[static_cast<size_t>(v)]);
  }
  std::vector<Vec3> welded;
  const std::vector<int> remap =
      WeldVertices(raw.points, options.weld_tolerance * box.Diagonal(), &welded);
  result.stats.welded_vertices = static_cast<int>(raw.points.size() - welded.size());
  // Re-index and drop vertices no face uses, keeping the order.
  std::vector<int> used(welded.size(), -1);
  std::vector<Vec3> compact;
  for (Face& f : raw.faces) {
    for (int& v : f) {
      const int w = remap[static_cast<size_t>(v)];
      if (used[static_cast<size_t>(w)] < 0) {
        used[static_cast<size_t>(w)] = static_cast<int>(compact.size());
        compact.push_back(welded[static_cast<size_t>(w)]);
      }
      v = used[static_cast<size_t>(w)];
    }
  }
  result.soup = TriangleMesh(std::move(compact), std::move(raw.faces));
  return result;
}

// A point cloud's points in our frame (units, up axis: +Z unless overridden) and the surface
// reconstructed through them.
// `format`: pcd, xyz or ply ("": by the path's extension).
RawSoup ImportCloudAs(const std::string& path, const std::string& format,
                      const MeshLoadOptions& options) {
  PointCloud cloud = ReadPointCloud(path, format);
  const SceneUp up = FromUpAxis(options.up_axis);
  for (Vec3& p : cloud.points) p = ToZUp(p, up) * options.unit_scale;
  Reconstruction r;
  try {
    r = ReconstructSurface(cloud.points);
  } catch (const MeshLoadError& e) {
    throw MeshLoadError(path + ": " + e.what());
  }
  RawSoup soup;
  soup.stats.sub_meshes = 1;
  soup.stats.input_vertices = static_cast<int>(cloud.points.size());
  soup.stats.cloud_points = static_cast<int>(cloud.points.size());
  soup.stats.cloud_invalid_points = cloud.invalid_points;
  soup.stats.cloud_points_used = r.points_used;
  soup.stats.reconstructed_faces = r.mesh.num_triangles();
  soup.points = r.mesh.vertices();
  soup.faces = r.mesh.faces();
  soup.cloud_points = std::move(cloud.points);
  return soup;
}

RawSoup ImportCloud(const std::string& path, const MeshLoadOptions& options) {
  return ImportCloudAs(path, "", options);
}

}  // namespace

std::string internal::CloudImportHelper() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path beside = self.parent_path() / "insp-import";
    if (::access(beside.c_str(), X_OK) == 0) return beside.string();
  }
#ifdef INSP_IMPORT_HELPER_PATH
  if (::access(INSP_IMPORT_HELPER_PATH, X_OK) == 0) return INSP_IMPORT_HELPER_PATH;
#endif
  return {};
}

namespace {

// The helper, or "" with a note on stderr (once): the cloud is then reconstructed in a forked
// child, and the surface may differ by a few faces between processes.
std::string CloudImportHelperOrNote() {
  std::string helper = internal::CloudImportHelper();
  static std::once_flag noted;
  if (helper.empty()) {
    std::call_once(noted, [] {
      std::fprintf(stderr,
                   "note: insp-import is not beside this program: point clouds are reconstructed "
                   "in a forked child, whose surface may differ by a few faces between runs\n");
    });
  }
  return helper;
}

// The reconstruction as read (no welding: its vertices are the cloud's points).
MeshReadResult CloudResult(RawSoup raw) {
  MeshReadResult result;
  result.stats = raw.stats;
  result.soup = TriangleMesh(std::move(raw.points), std::move(raw.faces));
  result.cloud_points = std::move(raw.cloud_points);
  return result;
}

}  // namespace

MeshReadResult ReadMeshFile(const std::string& path, const MeshLoadOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("mesh load options: " + why);
  if (!options.allowed_roots.empty() && !InsideOneOf(Resolved(path), options.allowed_roots)) {
    throw MeshAccessError(path + ": outside the folders meshes may be read from (" +
                          FolderList(options.allowed_roots) + ")");
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw MeshLoadError(path + ": no such file");
  }
  if (std::filesystem::file_size(path, ec) == 0) throw MeshLoadError(path + ": the file is empty");

  // A point cloud's reading and reconstruction (CGAL's) are isolated as assimp's import is.
  if (IsPointCloudFile(path))
    return CloudResult(options.isolate_importer
                           ? ImportIsolated(path, options, ImportCloud,
                                            "the surface reconstruction",
                                            CloudImportHelperOrNote())
                           : ImportCloud(path, options));
  return Welded(options.isolate_importer
                    ? ImportIsolated(path, options, ImportWithAssimp, "the importer")
                    : ImportWithAssimp(path, options),
                options);
}

namespace internal {

int RunCloudImportHelper(int argc, char** argv) {
  if (argc != 8 || std::string(argv[1]) != "--cloud") {
    std::fprintf(stderr,
                 "insp-import: reads a point cloud for the mesh loader (ReadMeshFile), which "
                 "starts it\nusage: insp-import --cloud OUT_FD PATH FORMAT UNIT_SCALE UP_AXIS "
                 "MEMORY_MB\n");
    return 2;
  }
  // A bad argument is named (ExecCloudHelper makes them: one here means another build's).
  const auto bad = [&](int i, const char* want) {
    std::fprintf(stderr, "insp-import: argument %d ('%s') is not %s\n", i, argv[i], want);
    return 2;
  };
  char* end = nullptr;
  const long fd = std::strtol(argv[2], &end, 10);
  if (*end != '\0' || fd < 0 || fd > 1 << 20) return bad(2, "a file descriptor");
  // A static (the importer is a plain function): "pcd", "xyz" or "ply", held in place.
  static std::string format;
  format = argv[4];
  if (format != "pcd" && format != "xyz" && format != "ply") return bad(4, "pcd, xyz or ply");
  MeshLoadOptions options;
  const char* scale_end = argv[5] + std::strlen(argv[5]);
  const std::from_chars_result scale =
      std::from_chars(argv[5], scale_end, options.unit_scale, std::chars_format::hex);
  if (scale.ec != std::errc() || scale.ptr != scale_end) return bad(5, "a hexadecimal scale");
  const long up = std::strtol(argv[6], &end, 10);
  if (*end != '\0' || up < static_cast<long>(UpAxis::kAuto) || up > static_cast<long>(UpAxis::kZ))
    return bad(6, "an up axis");
  options.up_axis = static_cast<UpAxis>(up);
  options.import_memory_limit_mb = std::strtoll(argv[7], &end, 10);
  std::string why;
  if (*end != '\0') return bad(7, "a memory limit (MB)");
  if (!options.IsValid(&why)) {
    std::fprintf(stderr, "insp-import: %s\n", why.c_str());
    return 2;
  }
  ChildImport(static_cast<int>(fd), argv[3], options,
              [](const std::string& path, const MeshLoadOptions& o) {
                return ImportCloudAs(path, format, o);
              });
}

}  // namespace internal

// --- Reading from memory, in process (the mesh fuzzer) ---------------------------------

namespace internal {
namespace {

// Opens no file: what a mesh read from memory refers to (a glTF's external buffers) is not
// there, and nothing on the disk is read instead.
class NoFilesIOSystem : public Assimp::IOSystem {
 public:
  bool Exists(const char*) const override { return false; }
  char getOsSeparator() const override { return '/'; }
  Assimp::IOStream* Open(const char*, const char*) override { return nullptr; }
  void Close(Assimp::IOStream* stream) override { delete stream; }
};

// The extensions an importer claims ("stl stla" -> {"stl", "stla"}).
std::vector<std::string> ExtensionsOf(const aiImporterDesc& desc) {
  std::vector<std::string> list;
  std::istringstream words(desc.mFileExtensions != nullptr ? desc.mFileExtensions : "");
  for (std::string w; words >> w;) list.push_back(Lower(w));
  return list;
}

}  // namespace

class MemoryMeshReader::Impl {
 public:
  Assimp::Importer importer;
};

MemoryMeshReader::MemoryMeshReader(const std::vector<std::string>& extensions)
    : impl_(std::make_unique<Impl>()) {
  Assimp::Importer& importer = impl_->importer;
  std::vector<Assimp::BaseImporter*> others;
  for (size_t i = 0; i < importer.GetImporterCount(); ++i) {
    const aiImporterDesc* desc = importer.GetImporterInfo(i);
    const std::vector<std::string> own =
        desc != nullptr ? ExtensionsOf(*desc) : std::vector<std::string>{};
    const bool wanted = std::any_of(own.begin(), own.end(), [&](const std::string& e) {
      return std::find(extensions.begin(), extensions.end(), e) != extensions.end();
    });
    if (!wanted) others.push_back(importer.GetImporter(i));
  }
  // Unregistered importers are not deleted by the importer; they are ours.
  for (Assimp::BaseImporter* other : others) {
    importer.UnregisterLoader(other);
    delete other;
  }
  importer.SetIOHandler(new NoFilesIOSystem);  // the importer owns it
}

MemoryMeshReader::~MemoryMeshReader() = default;

MeshReadResult MemoryMeshReader::Read(const void* data, size_t size, const std::string& extension,
                                      const MeshLoadOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("mesh load options: " + why);
  const std::string name = "<memory>." + extension;
  if (size == 0) throw MeshLoadError(name + ": the file is empty");
  Assimp::Importer& importer = impl_->importer;
  Configure(&importer, options);
  const aiScene* scene =
      importer.ReadFileFromMemory(data, size, kImportSteps, Lower(extension).c_str());
  if (scene == nullptr) ThrowReadFailure(name, "." + Lower(extension), importer, options);
  return Welded(SoupFromScene(name, importer, scene, options), options);
}

}  // namespace internal

namespace {

void WriteStl(const TriangleMesh& mesh, std::ofstream& out) {
  char header[80] = "insp binary STL";
  out.write(header, sizeof(header));
  const uint32_t n = static_cast<uint32_t>(mesh.num_triangles());
  out.write(reinterpret_cast<const char*>(&n), sizeof(n));
  for (const Triangle& t : mesh.triangles()) {
    float values[12];
    const Vec3* vs[4] = {&t.normal, &t.a, &t.b, &t.c};
    for (int i = 0; i < 4; ++i) {
      for (int k = 0; k < 3; ++k) values[i * 3 + k] = static_cast<float>((*vs[i])[k]);
    }
    out.write(reinterpret_cast<const char*>(values), sizeof(values));
    const uint16_t attributes = 0;
    out.write(reinterpret_cast<const char*>(&attributes), sizeof(attributes));
  }
}

}  // namespace

void WriteMeshFile(const TriangleMesh& mesh, const std::string& path) {
  const std::string ext = Extension(path);
  if (ext != ".stl" && ext != ".obj" && ext != ".ply" && ext != ".off") {
    throw std::runtime_error(path + ": cannot write format '" + ext +
                             "' (use .stl, .obj, .ply, .off)");
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out.precision(17);
  if (ext == ".stl") {
    WriteStl(mesh, out);
  } else if (ext == ".obj") {
    out << "# written by insp\n";
    for (const Vec3& v : mesh.vertices())
      out << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    for (const Face& f : mesh.faces())
      out << "f " << f[0] + 1 << ' ' << f[1] + 1 << ' ' << f[2] + 1 << '\n';
  } else if (ext == ".ply") {
    out << "ply\nformat ascii 1.0\ncomment written by insp\nelement vertex " << mesh.num_vertices()
        << "\nproperty double x\nproperty double y\nproperty double z\nelement face "
        << mesh.num_triangles() << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (const Vec3& v : mesh.vertices()) out << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    for (const Face& f : mesh.faces()) out << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
  } else {
    out << "OFF\n" << mesh.num_vertices() << ' ' << mesh.num_triangles() << " 0\n";
    for (const Vec3& v : mesh.vertices()) out << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    for (const Face& f : mesh.faces()) out << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
  }
  out.close();
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace insp::geometry
