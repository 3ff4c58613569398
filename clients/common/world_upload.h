// A world on inspectord from what a user names on the command line: a built-in scene by name,
// a mesh file sent with the files it refers to (in parts when large), or a world file sent as
// a bundle (the YAML and the files it names). What the server loads is what loading it here
// loads (geometry::LoadWorld with the same options), so planning it there plans the same world.
#pragma once

#include <optional>
#include <string>

#include "insp/v1/world.pb.h"
#include "rpc_client.h"

namespace insp::client {

struct WorldSource {
  std::string scene_or_file;             // built-in scene, mesh file or world file (.yaml)
  std::string units = "m";               // mesh files (and world files that give none)
  std::string up_axis = "auto";          // the same
  std::optional<double> workspace_margin_m;
  // The scene's / world file's obstacles known to the server from the start; false: only in
  // the server's truth (its simulator flies against them; a client simulator holds its own).
  bool obstacles_known = false;
  bool shared = false;  // every client of the server may see, plan and fly it
};

/// World/Create for `source`; the world is the client's current one from then on. Throws
/// RpcFailure for what the server refused, geometry's MeshLoadError / std::invalid_argument
/// for a file that cannot be sent (unreadable, or referring to a file outside its folder).
v1::WorldInfo CreateWorld(RpcClient& rpc, const WorldSource& source);

/// Sends `bytes` with UploadPart in parts of at most `part_bytes`; returns the upload id.
std::string Upload(RpcClient& rpc, const std::string& bytes, size_t part_bytes = size_t{8} << 20);

}  // namespace insp::client
