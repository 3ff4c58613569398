// Files only where allowed (issue 14): World/LoadMesh by path reads only inside the server's
// data_dirs, resolved with realpath, so that neither `..` nor a symlink leads out; outside them
// the answer is PERMISSION_DENIED naming the setting, the same whether the file exists or not
// (no file-existence oracle); a server without data_dirs reads no path at all. A mesh (sent or
// by path) cannot make the importer read another file: a sent one reads only the files sent
// with it, one by path only inside data_dirs; a world bundle likewise.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "insp/v1/world.pb.h"
#include "rpc_client.h"
#include "support.h"

namespace {

namespace fs = std::filesystem;
namespace v1 = insp::v1;
using insp::client::RpcClient;
using insp::client::RpcFailure;
using insp::test::Daemon;

const char* kModel = "/usr/share/assimp/models/STL/sphereWithHole.stl";

struct Answer {
  v1::Code code;
  std::string message;
};

Answer Load(RpcClient& rpc, const std::string& path) {
  v1::LoadMeshRequest r;
  r.set_path(path);
  try {
    v1::WorldInfo info;
    rpc.Call("/insp.v1.World/LoadMesh", r, &info, 60.0);
    return {v1::OK, std::to_string(info.triangles())};
  } catch (const RpcFailure& e) {
    return {e.code(), e.what()};
  }
}

class Files : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("files-test-" + std::to_string(getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "data" / "site");
    fs::copy_file(kModel, root_ / "data" / "site" / "sphere.stl");
    fs::copy_file(kModel, root_ / "outside.stl");
    fs::create_symlink(root_ / "outside.stl", root_ / "data" / "link-out.stl");
    fs::create_symlink("/etc/passwd", root_ / "data" / "passwd.stl");
  }
  void TearDown() override { fs::remove_all(root_); }
  std::string Data() const { return (root_ / "data").string(); }
  fs::path root_;
};

TEST_F(Files, PathsAreReadOnlyInsideDataDirsAndOutsideTheAnswerRevealsNothing) {
  Daemon server(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\ndata_dirs: [" +
      Data() + "]\n");
  RpcClient rpc(server.endpoint(), 60.0, 1);
  // Inside: absolute, relative (to the first data dir), with a `..` that stays inside.
  EXPECT_EQ(Load(rpc, Data() + "/site/sphere.stl").code, v1::OK);
  EXPECT_EQ(Load(rpc, "site/sphere.stl").code, v1::OK);
  EXPECT_EQ(Load(rpc, Data() + "/site/../site/sphere.stl").code, v1::OK);
  EXPECT_EQ(Load(rpc, "site/missing.stl").code, v1::NOT_FOUND);
  // Out: `..`, a symlink out, an absolute path elsewhere, a device — existing or not, the same
  // code and the same words but for the path.
  const std::vector<std::string> out = {
      "../outside.stl",    Data() + "/link-out.stl", "passwd.stl", "/etc/shadow",
      "/etc/no-such-file", "../no-such-file.stl",    "/dev/zero",  Data() + "/../outside.stl"};
  std::set<std::string> messages;
  for (const std::string& p : out) {
    const Answer a = Load(rpc, p);
    EXPECT_EQ(a.code, v1::PERMISSION_DENIED) << p << ": " << a.message;
    EXPECT_NE(a.message.find("data_dirs"), std::string::npos) << a.message;
    messages.insert(std::regex_replace(a.message, std::regex("path '[^']*'"), "path 'P'"));
  }
  EXPECT_EQ(messages.size(), 1u) << "the answers differ: an oracle";
  // The server still serves.
  EXPECT_EQ(Load(rpc, "site/sphere.stl").code, v1::OK);
}

TEST_F(Files, WithoutDataDirsNoPathIsRead) {
  Daemon server(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\n");
  RpcClient rpc(server.endpoint(), 60.0, 1);
  for (const std::string& p : {Data() + "/site/sphere.stl", std::string("/etc/shadow")}) {
    const Answer a = Load(rpc, p);
    EXPECT_EQ(a.code, v1::PERMISSION_DENIED) << a.message;
    EXPECT_NE(a.message.find("none configured"), std::string::npos) << a.message;
  }
}

// One triangle in glTF, its buffer (36 bytes: three float corners) in the file `uri` names.
std::string GltfTriangle(const std::string& uri) {
  return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],)"
         R"("nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],)"
         R"("buffers": [{"byteLength": 36, "uri": ")" +
         uri +
         R"("}], "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],)"
         R"("accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",)"
         R"("min": [0, 0, 0], "max": [4, 4, 0]}]})";
}

std::string TriangleBuffer() {
  const float corners[9] = {0, 0, 0, 4, 0, 0, 0, 4, 0};
  return std::string(reinterpret_cast<const char*>(corners), sizeof corners);
}

Answer Create(RpcClient& rpc, const v1::CreateWorldRequest& r, v1::WorldInfo* info = nullptr) {
  try {
    v1::WorldInfo got;
    rpc.Call("/insp.v1.World/Create", r, &got, 60.0);
    if (info) *info = got;
    return {v1::OK, std::to_string(got.triangles())};
  } catch (const RpcFailure& e) {
    return {e.code(), e.what()};
  }
}

TEST_F(Files, AMeshMakesTheServerReadOnlyItselfAndTheFilesSentWithIt) {
  // A valid buffer outside: read, the triangle would load.
  const std::string outside = (root_ / "outside.bin").string();
  std::ofstream(outside, std::ios::binary) << TriangleBuffer();
  std::ofstream(root_ / "data" / "site" / "up.gltf") << GltfTriangle("../../outside.bin");
  Daemon server(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\ndata_dirs: [" +
      Data() + "]\n");
  RpcClient rpc(server.endpoint(), 60.0, 1);
  const auto sent = [](const std::string& uri, bool with_buffer) {
    v1::CreateWorldRequest r;
    r.mutable_mesh()->set_data(GltfTriangle(uri));
    r.mutable_mesh()->set_format("gltf");
    if (with_buffer) {
      v1::BundleFile* f = r.mutable_mesh()->add_files();
      f->set_name("parts/tri.bin");
      f->set_data(TriangleBuffer());
    }
    return r;
  };
  // The buffer sent with it: read (one triangle, by hand).
  EXPECT_EQ(Create(rpc, sent("parts/tri.bin", true)).message, "1");
  // A relative name leading out: refused before it is opened, whether it exists or not.
  for (const std::string uri : {"../outside.bin", "../../../../../../etc/passwd",
                                "../../no-such-file"}) {
    const Answer a = Create(rpc, sent(uri, false));
    EXPECT_EQ(a.code, v1::PERMISSION_DENIED) << uri << ": " << a.message;
    EXPECT_NE(a.message.find("outside the folders it may read from (the sent files)"),
              std::string::npos)
        << a.message;
    EXPECT_EQ(a.message.find("/tmp/inspectord-"), std::string::npos) << a.message;
  }
  // An absolute one: assimp's glTF importer looks for it under the mesh's folder, where no
  // file was sent by that name — the file outside is not read.
  for (const std::string& uri : {outside, std::string("/etc/passwd")}) {
    const Answer a = Create(rpc, sent(uri, false));
    EXPECT_EQ(a.code, v1::INVALID_ARGUMENT) << uri << ": " << a.message;
    EXPECT_NE(a.message.find("could not open referenced file"), std::string::npos) << a.message;
  }
  // By path, inside data_dirs, naming a file outside them: refused too.
  const Answer by_path = Load(rpc, "site/up.gltf");
  EXPECT_EQ(by_path.code, v1::PERMISSION_DENIED) << by_path.message;
  // Names that would leave the folder the files are written to.
  for (const std::string name : {"../x.bin", "/tmp/x.bin", "a//b.bin", "./x.bin", ""}) {
    v1::CreateWorldRequest r = sent("tri.bin", false);
    v1::BundleFile* f = r.mutable_mesh()->add_files();
    f->set_name(name);
    f->set_data(TriangleBuffer());
    const Answer a = Create(rpc, r);
    EXPECT_EQ(a.code, v1::INVALID_ARGUMENT) << name << ": " << a.message;
    EXPECT_NE(a.message.find("file '" + name + "': "), std::string::npos) << a.message;
  }
  EXPECT_FALSE(fs::exists(root_ / "x.bin"));
}

TEST_F(Files, AWorldBundleIsTheWorldFileWithTheFilesItNamesAndNothingElse) {
  Daemon server(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\n");
  RpcClient rpc(server.endpoint(), 60.0, 1);
  const std::string stl = [] {
    std::ifstream in(kModel, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  const auto bundle = [&](const std::string& yaml, bool known) {
    v1::CreateWorldRequest r;
    r.mutable_bundle()->set_world_yaml(yaml);
    r.mutable_bundle()->set_obstacles_known(known);
    r.mutable_bundle()->set_name("hangar");
    v1::BundleFile* f = r.mutable_bundle()->add_files();
    f->set_name("cad/sphere.stl");
    f->set_data(stl);
    return r;
  };
  const std::string yaml =
      "mesh: cad/sphere.stl\nunits: 2\nobstacles:\n"
      "  - {name: mast, centre: [3, -1.5, 3], radii: [0.3, 0.3, 3]}\n";
  v1::WorldInfo known, learned;
  ASSERT_EQ(Create(rpc, bundle(yaml, true), &known).code, v1::OK);
  ASSERT_EQ(Create(rpc, bundle(yaml, false), &learned).code, v1::OK);
  EXPECT_EQ(known.name(), "hangar");
  EXPECT_EQ(known.triangles(), 292);  // the sphere's, as `insp world info` reads it
  EXPECT_EQ(known.known_obstacles(), 1);
  EXPECT_EQ(learned.known_obstacles(), 0);  // only in the world's truth
  EXPECT_NE(known.world_id(), learned.world_id());
  // Units 2: the sphere's 3-unit box is 6 m.
  EXPECT_NEAR(known.workspace_max().x() - known.workspace_min().x(), 6.0 + 2 * 6.0, 1e-6);
  // The same bundle again is the same world.
  v1::WorldInfo again;
  ASSERT_EQ(Create(rpc, bundle(yaml, true), &again).code, v1::OK);
  EXPECT_EQ(again.world_id(), known.world_id());
  // A world file naming a file not sent, or one outside: PERMISSION_DENIED or not found — never
  // a file of the server's.
  for (const std::string& mesh : {std::string("../outside.stl"), std::string("/etc/passwd"),
                                  (root_ / "outside.stl").string()}) {
    const Answer a = Create(rpc, bundle("mesh: " + mesh + "\n", true));
    EXPECT_EQ(a.code, v1::PERMISSION_DENIED) << mesh << ": " << a.message;
  }
  const Answer missing = Create(rpc, bundle("mesh: cad/other.stl\n", true));
  EXPECT_EQ(missing.code, v1::INVALID_ARGUMENT) << missing.message;
  EXPECT_EQ(missing.message, "INVALID_ARGUMENT: cad/other.stl: no such file");
  // A world file's mistakes are named as in the file the client wrote.
  const Answer typo = Create(rpc, bundle("mesh: cad/sphere.stl\nunit: mm\n", true));
  EXPECT_EQ(typo.code, v1::INVALID_ARGUMENT);
  EXPECT_NE(typo.message.find("world.yaml: "), std::string::npos) << typo.message;
  EXPECT_NE(typo.message.find("unit"), std::string::npos) << typo.message;
}

TEST_F(Files, ADataDirThatIsNoDirectoryStopsTheServerAtStart) {
  EXPECT_THROW(Daemon("endpoint: tcp://127.0.0.1:*\ndata_dirs: [" + Data() + "/site/sphere.stl]\n"),
               std::runtime_error);
}

}  // namespace
