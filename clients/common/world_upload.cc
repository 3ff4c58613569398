#include "world_upload.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "insp/geometry/scenes.h"
#include "insp/geometry/world.h"

namespace insp::client {
namespace {

constexpr size_t kInlineBytes = size_t{8} << 20;  // larger files go in UploadPart parts

std::string Extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  if (!ext.empty()) ext.erase(0, 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A file's bytes in the request itself, or uploaded before it when large.
template <typename Message>
void SetContent(RpcClient& rpc, const std::string& bytes, Message* m) {
  if (bytes.size() <= kInlineBytes) {
    m->set_data(bytes);
  } else {
    m->set_upload_id(Upload(rpc, bytes));
  }
}

void AddFiles(RpcClient& rpc, const std::vector<geometry::BundledFile>& files,
              google::protobuf::RepeatedPtrField<v1::BundleFile>* out) {
  for (const geometry::BundledFile& f : files) {
    v1::BundleFile* file = out->Add();
    file->set_name(f.name);
    SetContent(rpc, ReadBytes(f.path), file);
  }
}

}  // namespace

std::string Upload(RpcClient& rpc, const std::string& bytes, size_t part_bytes) {
  static std::atomic<int> next{0};
  const std::string id =
      "insp-" + std::to_string(::getpid()) + "-" + std::to_string(next.fetch_add(1));
  for (size_t offset = 0; offset < bytes.size(); offset += part_bytes) {
    v1::UploadPartRequest part;
    part.set_upload_id(id);
    part.set_offset(offset);
    part.set_data(bytes.substr(offset, part_bytes));
    v1::UploadPartReply r;
    rpc.Call("/insp.v1.World/UploadPart", part, &r, 120.0);
  }
  return id;
}

v1::WorldInfo CreateWorld(RpcClient& rpc, const WorldSource& source) {
  const std::string& what = source.scene_or_file;
  v1::CreateWorldRequest create;
  create.set_shared(source.shared);
  const std::string ext = Extension(what);
  if (geometry::IsBuiltinScene(what)) {
    if (source.units != "m" || source.up_axis != "auto")
      throw std::invalid_argument("units and up axis are for mesh files, not the built-in '" +
                                  what + "'");
    create.mutable_scene()->set_scene(what);
    create.mutable_scene()->set_obstacles_known(source.obstacles_known);
  } else if (ext == "yaml" || ext == "yml") {
    const geometry::WorldFileBundle bundle = geometry::BundleWorldFile(what);
    v1::WorldBundle* b = create.mutable_bundle();
    b->set_world_yaml(bundle.world_yaml);
    AddFiles(rpc, bundle.files, b->mutable_files());
    b->set_obstacles_known(source.obstacles_known);
    b->set_name(what);  // as loading it here names it
    b->set_units(source.units);
    b->set_up_axis(source.up_axis);
    if (source.workspace_margin_m) b->set_workspace_margin_m(*source.workspace_margin_m);
  } else {
    v1::LoadMeshRequest* mesh = create.mutable_mesh();
    SetContent(rpc, ReadBytes(what), mesh);
    geometry::MeshLoadOptions load;
    load.unit_scale = geometry::ParseUnitScale(source.units);
    load.up_axis = geometry::ParseUpAxis(source.up_axis);
    AddFiles(rpc, geometry::MeshReferencedFiles(what, load), mesh->mutable_files());
    mesh->set_format(ext);
    mesh->set_units(source.units);
    mesh->set_up_axis(source.up_axis);
    mesh->set_name(what);  // the name the plan carries, as when loaded here
    if (source.workspace_margin_m) mesh->set_workspace_margin_m(*source.workspace_margin_m);
  }
  v1::WorldInfo info;
  rpc.Call("/insp.v1.World/Create", create, &info, 600.0);
  return info;
}

}  // namespace insp::client
