// World/*: the worlds as resources (created from a scene, a mesh or an upload; found, listed,
// deleted, evicted), the files a request may name (data_dirs) and uploads.
#include <malloc.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <utility>

#include "handlers_internal.h"
#include "insp/geometry/mesh_io.h"
#include "insp/geometry/scenes.h"
#include "insp/mission/log.h"
#include "insp/v1/world.pb.h"
#include "insp/wire/convert.h"
#include "service_state.h"

namespace insp::service {
namespace {

// Unfinished uploads: a client's at once (a bundle's large files each take one), the bytes of
// one, and of all clients' together (what the server holds in memory for them).
constexpr size_t kMaxUploadsPerClient = 16;
constexpr size_t kMaxUploadBytes = size_t{1} << 30;
constexpr size_t kMaxUploadedBytes = size_t{4} << 30;

using wire::ToProto;

void Describe(const LoadedWorld& w, v1::WorldInfo* info) {
  const geometry::World& world = *w.world;
  info->set_name(ValidUtf8(world.name));
  info->set_world_id(w.id);
  info->set_triangles(world.mesh->num_triangles());
  info->set_surface_area_m2(world.mesh->surface_area());
  info->set_closed(world.mesh_report.closed);
  ToProto(world.workspace.min, info->mutable_workspace_min());
  ToProto(world.workspace.max, info->mutable_workspace_max());
  info->set_known_obstacles(static_cast<int>(world.obstacles.size()));
  info->set_shared(w.shared);
  for (const std::string& warning : world.mesh_report.warnings)
    info->add_warnings(ValidUtf8(warning));
}

std::string UploadKey(const std::string& client, const std::string& id) {
  return client + '\n' + id;  // a client's uploads are its own
}

}  // namespace

bool ServiceState::Visible(const LoadedWorld& w, const std::string& client, bool viewing) const {
  const bool browser = client.empty();  // the ws endpoint's peers (see ClientOf)
  return w.shared || w.owner == client || (viewing && browser && config_.ws_viewers_see_all_worlds);
}

bool ServiceState::Flown(uint64_t world_id) const {
  if (const auto pin = pinned_.find(world_id); pin != pinned_.end() && pin->second > 0) return true;
  for (const auto& [token, s] : sessions_) {
    if (!s->world || s->world->id != world_id) continue;
    std::lock_guard<std::mutex> lock(s->view_mutex);
    if (!s->view.done) return true;
  }
  return false;
}

std::shared_ptr<const LoadedWorld> ServiceState::WorldFor(const std::string& client,
                                                          uint64_t world_id, bool viewing,
                                                          std::shared_ptr<void>* pin) {
  std::lock_guard<std::mutex> lock(mutex_);
  uint64_t id = world_id;
  if (id == 0) {
    const auto current = current_.find(client);
    id = current != current_.end() ? current->second : default_world_;
    if (id == 0)
      throw RpcError(v1::FAILED_PRECONDITION,
                     "no world: create one (World/Create, LoadScene or LoadMesh) or name it by "
                     "world_id");
  }
  const auto it = worlds_.find(id);
  // Another client's private world is not found: its existence is not revealed.
  if (it == worlds_.end() || !Visible(*it->second, client, viewing))
    throw RpcError(v1::NOT_FOUND,
                   "world " + std::to_string(id) + " not found (unknown, deleted or evicted)");
  used_[id] = Clock::now();
  if (pin) {
    ++pinned_[id];
    *pin = std::shared_ptr<void>(nullptr, [this, id](void*) {
      std::lock_guard<std::mutex> unpin(mutex_);
      if (--pinned_[id] == 0) pinned_.erase(id);
    });
  }
  return it->second;
}

std::vector<std::shared_ptr<const LoadedWorld>> ServiceState::VisibleWorlds(
    const std::string& client) const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<const LoadedWorld>> out;
  for (const auto& [id, w] : worlds_)
    if (Visible(*w, client, true)) out.push_back(w);
  return out;
}

void ServiceState::DeleteWorld(const std::string& client, uint64_t world_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = worlds_.find(world_id);
  if (it == worlds_.end() || !Visible(*it->second, client))
    throw RpcError(v1::NOT_FOUND, "world " + std::to_string(world_id) +
                                      " not found (unknown, deleted or evicted)");
  if (it->second->owner != client || client.empty())  // browsers (no identity) delete nothing
    throw RpcError(v1::PERMISSION_DENIED, "world " + std::to_string(world_id) +
                                              " is shared by another client: only "
                                              "its creator may delete it");
  if (Flown(world_id))
    throw RpcError(v1::FAILED_PRECONDITION, "world " + std::to_string(world_id) +
                                                " is flown by a running mission: stop it first");
  Forget(world_id);
}

void ServiceState::Forget(uint64_t world_id) {
  worlds_.erase(world_id);
  used_.erase(world_id);
  for (auto it = plans_.begin(); it != plans_.end();)
    it = it->second.first == world_id ? plans_.erase(it) : std::next(it);
  // current_ keeps naming it: a request for "my current world" then hears it is gone
  // (NOT_FOUND) instead of flying another.
  if (default_world_ == world_id) default_world_ = 0;
}

std::shared_ptr<const LoadedWorld> ServiceState::Known(const std::string& client, bool shared,
                                                       const std::string& key) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [id, w] : worlds_) {
    if (w->key == key && w->owner == client && w->shared == shared) {
      current_[client] = id;
      used_[id] = Clock::now();
      return w;
    }
  }
  return nullptr;
}

std::shared_ptr<const LoadedWorld> ServiceState::Install(
    std::shared_ptr<const geometry::World> world, std::shared_ptr<const geometry::World> truth,
    const std::string& client, bool shared, const std::string& key) {
  const int n = world->mesh->num_triangles();
  if (n > config_.max_mesh_triangles)
    throw RpcError(v1::RESOURCE_EXHAUSTED,
                   "the mesh has " + std::to_string(n) + " triangles; this server takes at most " +
                       std::to_string(config_.max_mesh_triangles) + " (max_mesh_triangles)");
  auto loaded = std::make_shared<LoadedWorld>();
  loaded->world = std::move(world);
  loaded->truth = std::move(truth);
  loaded->owner = client;
  loaded->shared = shared;
  loaded->key = key;
  std::lock_guard<std::mutex> lock(mutex_);
  // Room within max_worlds and max_world_triangles: the least recently used worlds no running
  // mission flies on go first — and none goes unless the new one then fits.
  std::vector<uint64_t> evictable;
  int64_t total = n;
  for (const auto& [id, w] : worlds_) {
    total += w->world->mesh->num_triangles();
    if (id != default_world_ && !Flown(id)) evictable.push_back(id);
  }
  std::sort(evictable.begin(), evictable.end(),
            [&](uint64_t a, uint64_t b) { return used_[a] < used_[b]; });
  size_t count = worlds_.size(), evict = 0;
  while (evict < evictable.size() &&
         (static_cast<int>(count) >= config_.max_worlds || total > config_.max_world_triangles)) {
    total -= worlds_[evictable[evict++]]->world->mesh->num_triangles();
    --count;
  }
  if (static_cast<int>(count) >= config_.max_worlds)
    throw RpcError(v1::RESOURCE_EXHAUSTED,
                   "the server holds its maximum of " + std::to_string(config_.max_worlds) +
                       " worlds (max_worlds) and running missions fly on all of them");
  if (total > config_.max_world_triangles)
    throw RpcError(v1::RESOURCE_EXHAUSTED,
                   "this world's " + std::to_string(n) +
                       " triangles do not fit in max_world_triangles (" +
                       std::to_string(config_.max_world_triangles) +
                       ") beside the worlds running missions fly on");
  for (size_t i = 0; i < evict; ++i) Forget(evictable[i]);
  loaded->id = next_world_id_++;
  worlds_[loaded->id] = loaded;
  used_[loaded->id] = Clock::now();
  current_[client] = loaded->id;
  return loaded;
}

std::shared_ptr<const LoadedWorld> ServiceState::CreateFromScene(const std::string& scene,
                                                                 bool obstacles_known,
                                                                 const std::string& client,
                                                                 bool shared) {
  if (!geometry::IsBuiltinScene(scene))
    throw RpcError(v1::NOT_FOUND, "no built-in scene '" + ValidUtf8(scene) + "'");
  const std::string key = "scene:" + scene + (obstacles_known ? ":known" : "");
  if (auto known = Known(client, shared, key)) return known;
  std::shared_ptr<const LoadedWorld> loaded;
  Guard([&] {
    auto truth = std::make_shared<const geometry::World>(geometry::LoadWorld(scene));
    // Shares the mesh and its index; solids only as their enclosing ellipsoids, if known.
    auto model =
        std::make_shared<geometry::World>(geometry::KnownWorld(*truth, obstacles_known));
    loaded = Install(std::move(model), std::move(truth), client, shared, key);
  });
  return loaded;
}

std::string ServiceState::TakeUpload(const std::string& client, const std::string& upload_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = uploads_.find(UploadKey(client, upload_id));
  if (it == uploads_.end())
    throw RpcError(v1::NOT_FOUND, "upload '" + ValidUtf8(upload_id) + "' not found");
  std::string bytes = std::move(it->second.data);
  uploads_.erase(it);
  return bytes;
}

namespace {

// A world from files the client sent, its errors naming the files as the client did; a file
// outside the sent ones (or data_dirs) is PERMISSION_DENIED.
geometry::World LoadConfined(const std::string& path, const geometry::WorldOptions& o,
                             const SentFiles* sent) {
  const auto unfold = [&](const char* what) { return sent ? sent->Unfolder(what) : what; };
  try {
    return geometry::LoadWorld(path, o);
  } catch (const geometry::MeshAccessError& e) {
    throw RpcError(v1::PERMISSION_DENIED, unfold(e.what()));
  } catch (const geometry::MeshLoadError& e) {
    throw RpcError(v1::INVALID_ARGUMENT, unfold(e.what()));
  } catch (const std::invalid_argument& e) {
    throw RpcError(v1::INVALID_ARGUMENT, unfold(e.what()));
  }
}

// What makes a sent file the same content: its name and its bytes.
std::string FileKey(const std::string& name, const std::string& bytes) {
  return std::to_string(name.size()) + ":" + name + ":" + mission::ContentHash(bytes) + ";";
}

// A sent file's extension names its importer: lower-case letters and digits only.
std::string CheckedFormat(const std::string& format) {
  const std::string ext = format.empty() ? "stl" : format;
  if (ext.size() > 16 ||
      ext.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789") != std::string::npos)
    throw RpcError(v1::INVALID_ARGUMENT, "format '" + ValidUtf8(ext) + "' is not a file extension");
  // A world file names other files: it is sent as a bundle, with them.
  if (ext == "yaml" || ext == "yml")
    throw RpcError(v1::INVALID_ARGUMENT,
                   "format '" + ext +
                       "': a world file is sent as a bundle (CreateWorldRequest.bundle), with "
                       "the files it names");
  return ext;
}

// The options a mesh request or a bundle gives for loading (LoadMeshRequest's and WorldBundle's
// units, up_axis and workspace_margin_m).
template <typename Request>
geometry::WorldOptions LoadOptions(const Request& r) {
  geometry::WorldOptions o;
  Guard([&] {
    if (!r.units().empty()) o.load.unit_scale = geometry::ParseUnitScale(r.units());
    if (!r.up_axis().empty()) o.load.up_axis = geometry::ParseUpAxis(r.up_axis());
    if (r.has_workspace_margin_m()) o.workspace_margin = r.workspace_margin_m();
  });
  return o;
}

// A sent world's identity: its kind, its files' content, and the request's options without
// the files (`options` has them cleared here).
template <typename Request>
std::string WorldKey(const std::string& kind, const std::string& content, Request* options) {
  options->clear_files();
  return kind + ":" + mission::ContentHash(content) + ":" +
         mission::ContentHash(options->SerializeAsString());
}

}  // namespace

// Writes the files a request sent into `sent`, returning what makes them the same content.
std::string ServiceState::AddSentFiles(
    const std::string& client, const google::protobuf::RepeatedPtrField<v1::BundleFile>& files,
    SentFiles* sent) {
  std::string key;
  for (const v1::BundleFile& f : files) {
    std::string bytes = f.has_upload_id() ? TakeUpload(client, f.upload_id()) : f.data();
    sent->Add(f.name(), bytes);
    key += FileKey(f.name(), bytes);
  }
  return key;
}

std::shared_ptr<const LoadedWorld> ServiceState::CreateFromMesh(const v1::LoadMeshRequest& req,
                                                                const std::string& client,
                                                                bool shared) {
  std::shared_ptr<const LoadedWorld> loaded;
  geometry::WorldOptions o = LoadOptions(req);
  std::vector<geometry::Ellipsoid> obstacles;
  for (int i = 0; i < req.obstacles_size(); ++i)
    obstacles.push_back(FromProto(req.obstacles(i), i));
  // Sent bytes go to a private folder with the files the mesh refers to, under a name with the
  // format's extension (the loader picks the importer by it); the importer reads nothing else.
  std::optional<SentFiles> sent;
  std::string path, content;
  if (req.has_data() || req.has_upload_id()) {
    const std::string ext = CheckedFormat(req.format());
    sent.emplace();
    content = AddSentFiles(client, req.files(), &*sent);
    const std::string bytes = req.has_data() ? req.data() : TakeUpload(client, req.upload_id());
    path = sent->Add("mesh." + ext, bytes);
    content = FileKey("mesh." + ext, bytes) + content;
    o.load.allowed_roots = {sent->folder()};
  } else if (req.has_path()) {
    if (req.files_size() != 0)
      throw RpcError(v1::INVALID_ARGUMENT,
                     "files go with a mesh's bytes (data or upload_id), not with a path");
    path = DataPath(req.path());  // before anything opens it
    struct stat st {};
    if (stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode))
      throw RpcError(v1::INVALID_ARGUMENT,
                     "path '" + ValidUtf8(req.path()) + "' is not a regular file in data_dirs");
    content = path + ":" + std::to_string(st.st_size) + ":" + std::to_string(st.st_mtime);
    o.load.allowed_roots = config_.data_dirs;  // nor may the mesh name a file outside them
  } else {
    throw RpcError(v1::INVALID_ARGUMENT, "LoadMesh needs data, upload_id or path");
  }
  // The same content with the same options is the same world.
  v1::LoadMeshRequest options = req;
  options.clear_source();
  const std::string key = WorldKey("mesh", content, &options);
  if (auto known = Known(client, shared, key)) return known;
  auto world = std::make_shared<geometry::World>(LoadConfined(path, o, sent ? &*sent : nullptr));
  // A world file by path keeps its own obstacles; the request's are added.
  world->obstacles.insert(world->obstacles.end(), obstacles.begin(), obstacles.end());
  if (!req.name().empty()) {
    world->name = ValidUtf8(req.name());
  } else if (sent) {  // not the private folder's path
    world->name = "uploaded " + std::filesystem::path(path).extension().string().substr(1) +
                  " mesh";
  }
  Guard([&] { loaded = Install(world, world, client, shared, key); });
  return loaded;
}

std::shared_ptr<const LoadedWorld> ServiceState::CreateFromBundle(const v1::WorldBundle& b,
                                                                  const std::string& client,
                                                                  bool shared) {
  geometry::WorldOptions o = LoadOptions(b);  // the defaults the world file can override
  if (b.world_yaml().empty()) throw RpcError(v1::INVALID_ARGUMENT, "the bundle has no world_yaml");
  SentFiles sent;
  const std::string content = FileKey("world.yaml", b.world_yaml()) +
                              AddSentFiles(client, b.files(), &sent);
  const std::string path = sent.Add("world.yaml", b.world_yaml());
  o.load.allowed_roots = {sent.folder()};
  v1::WorldBundle options = b;
  options.clear_world_yaml();
  const std::string key = WorldKey("bundle", content, &options);
  if (auto known = Known(client, shared, key)) return known;
  auto truth = std::make_shared<geometry::World>(LoadConfined(path, o, &sent));
  if (truth->name == path)  // the world file gives no name
    truth->name = b.name().empty() ? "world bundle" : ValidUtf8(b.name());
  // Shares the mesh and its index; solids only as their enclosing ellipsoids, if known.
  auto model =
      std::make_shared<geometry::World>(geometry::KnownWorld(*truth, b.obstacles_known()));
  std::shared_ptr<const LoadedWorld> loaded;
  Guard([&] { loaded = Install(std::move(model), std::move(truth), client, shared, key); });
  return loaded;
}

std::string ServiceState::DataPath(const std::string& requested) const {
  const std::string refused =
      "path '" + requested + "': files are read by path only inside the server's data_dirs (" +
      (config_.data_dirs.empty() ? std::string("none configured: upload the file instead")
                                 : std::to_string(config_.data_dirs.size()) + " configured") +
      ")";
  if (config_.data_dirs.empty() || requested.empty() || requested.find('\0') != std::string::npos)
    throw RpcError(v1::PERMISSION_DENIED, refused);
  const std::filesystem::path asked(requested);
  const std::filesystem::path full =
      asked.is_absolute() ? asked : std::filesystem::path(config_.data_dirs.front()) / asked;
  // Where it really leads (symlinks, `..`): realpath of the part that exists, which opens
  // nothing, and the rest lexically — so that the answer outside data_dirs is the same whether
  // the file exists or not.
  std::error_code ec;
  const std::filesystem::path real = std::filesystem::weakly_canonical(full, ec);
  if (ec) throw RpcError(v1::PERMISSION_DENIED, refused);
  const bool exists = std::filesystem::exists(real, ec) && !ec;
  for (const std::string& dir : config_.data_dirs) {
    std::error_code dec;
    const std::filesystem::path root = std::filesystem::canonical(dir, dec);
    if (dec) continue;
    const auto [end, at] = std::mismatch(root.begin(), root.end(), real.begin(), real.end());
    if (end != root.end()) continue;  // not under this one
    if (!exists)
      throw RpcError(v1::NOT_FOUND, "path '" + requested + "' is not a file in data_dirs");
    return real.string();
  }
  throw RpcError(v1::PERMISSION_DENIED, refused);
}

void ServiceState::RegisterWorldService(Dispatcher* d) {
  d->Register<v1::CreateWorldRequest, v1::WorldInfo>(
      "/insp.v1.World/Create", [this](const auto& req, auto* reply, CallContext& c) {
        std::shared_ptr<const LoadedWorld> w;
        if (req.has_scene()) {
          w = CreateFromScene(req.scene().scene(), req.scene().obstacles_known(), c.client,
                              req.shared());
        } else if (req.has_mesh()) {
          w = CreateFromMesh(req.mesh(), c.client, req.shared());
        } else if (req.has_bundle()) {
          w = CreateFromBundle(req.bundle(), c.client, req.shared());
        } else {
          throw RpcError(v1::INVALID_ARGUMENT, "Create needs a scene, a mesh or a bundle");
        }
        Describe(*w, reply);
      });
  d->Register<v1::GetWorldRequest, v1::WorldInfo>(
      "/insp.v1.World/Get", [this](const auto& req, auto* reply, CallContext& c) {
        if (req.world_id() == 0) throw RpcError(v1::INVALID_ARGUMENT, "world_id is required");
        Describe(*WorldFor(c.client, req.world_id(), true), reply);
      });
  d->Register<v1::ListWorldsRequest, v1::ListWorldsReply>(
      "/insp.v1.World/List", [this](const auto&, auto* reply, CallContext& c) {
        for (const auto& w : VisibleWorlds(c.client)) Describe(*w, reply->add_worlds());
      });
  d->Register<v1::DeleteWorldRequest, v1::DeleteWorldReply>(
      "/insp.v1.World/Delete", [this](const auto& req, auto*, CallContext& c) {
        DeleteWorld(c.client, req.world_id());
        // The world is freed; give its pages back (glibc keeps the free pages inside its
        // arenas for reuse: tens of MB a world), outside the lock. See inspectord_main.cc.
        malloc_trim(0);
      });
  d->Register<v1::LoadSceneRequest, v1::WorldInfo>(
      "/insp.v1.World/LoadScene", [this](const auto& req, auto* reply, CallContext& c) {
        Describe(*CreateFromScene(req.scene(), req.obstacles_known(), c.client, false), reply);
      });
  d->Register<v1::LoadMeshRequest, v1::WorldInfo>(
      "/insp.v1.World/LoadMesh", [this](const auto& req, auto* reply, CallContext& c) {
        Describe(*CreateFromMesh(req, c.client, false), reply);
      });
  d->Register<v1::UploadPartRequest, v1::UploadPartReply>(
      "/insp.v1.World/UploadPart", [this](const auto& req, auto* reply, CallContext& c) {
        const std::string& id = req.upload_id();
        if (id.empty() || id.size() > 64 ||
            id.find_first_not_of(
                "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_") !=
                std::string::npos)
          throw RpcError(v1::INVALID_ARGUMENT, "upload_id must be 1 to 64 letters, digits, - or _");
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = uploads_.find(UploadKey(c.client, id));
        if (it == uploads_.end()) {
          if (req.offset() != 0)
            throw RpcError(v1::FAILED_PRECONDITION,
                           "upload '" + id + "' has not started: its first part is at offset 0");
          const std::string mine = UploadKey(c.client, "");
          size_t of_client = 0;
          for (const auto& [key, upload] : uploads_)
            of_client += key.compare(0, mine.size(), mine) == 0;
          if (of_client >= kMaxUploadsPerClient)
            throw RpcError(v1::RESOURCE_EXHAUSTED, "this client has its maximum of " +
                                                       std::to_string(kMaxUploadsPerClient) +
                                                       " unfinished uploads");
          it = uploads_.emplace(UploadKey(c.client, id), Upload{}).first;
        }
        Upload& u = it->second;
        u.last_used = Clock::now();
        const uint64_t have = u.data.size();
        if (req.offset() + req.data().size() == have && req.offset() <= have &&
            u.data.compare(req.offset(), req.data().size(), req.data()) == 0) {
          reply->set_received(have);  // the last part again (a retry)
          return;
        }
        if (req.offset() != have)
          throw RpcError(v1::FAILED_PRECONDITION,
                         "upload '" + id + "' has " + std::to_string(have) +
                             " bytes; a part at offset " + std::to_string(req.offset()) +
                             " does not follow");
        if (have + req.data().size() > kMaxUploadBytes)
          throw RpcError(
              v1::RESOURCE_EXHAUSTED,
              "upload '" + id + "' would pass " + std::to_string(kMaxUploadBytes >> 20) + " MiB");
        size_t held = 0;
        for (const auto& [key, upload] : uploads_) held += upload.data.size();
        if (held + req.data().size() > kMaxUploadedBytes)
          throw RpcError(v1::RESOURCE_EXHAUSTED,
                         "the server holds " + std::to_string(kMaxUploadedBytes >> 30) +
                             " GiB of unfinished uploads: finish or let them expire first");
        u.data += req.data();
        reply->set_received(u.data.size());
      });
  d->Register<v1::InfoRequest, v1::WorldInfo>(
      "/insp.v1.World/Info", [this](const auto& req, auto* reply, CallContext& c) {
        Describe(*WorldFor(c.client, req.world_id(), true), reply);
      });
  d->Register<v1::MeshRequest, v1::MeshReply>(
      "/insp.v1.World/Mesh", [this](const auto& req, auto* reply, CallContext& c) {
        const auto w = WorldFor(c.client, req.world_id(), true);
        const geometry::TriangleMesh& mesh = *w->world->mesh;
        std::vector<float> vertices;
        vertices.reserve(3 * mesh.vertices().size());
        for (const geometry::Vec3& v : mesh.vertices())
          for (int k = 0; k < 3; ++k) vertices.push_back(static_cast<float>(v[k]));
        std::vector<uint32_t> indices;
        indices.reserve(3 * mesh.faces().size());
        for (const geometry::Face& f : mesh.faces())
          for (int k = 0; k < 3; ++k) indices.push_back(static_cast<uint32_t>(f[k]));
        static_assert(sizeof(float) == 4 && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__);
        reply->set_world_id(w->id);
        reply->set_vertices(Bytes(vertices.data(), 4 * vertices.size()));
        reply->set_triangles(Bytes(indices.data(), 4 * indices.size()));
        reply->set_triangle_count(mesh.num_triangles());
        for (const auto& o : w->world->obstacles) ToProto(o, reply->add_known_obstacles());
      });
}

}  // namespace insp::service
