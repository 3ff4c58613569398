// Files only where allowed (issue 14): World/LoadMesh by path reads only inside the server's
// data_dirs, resolved with realpath, so that neither `..` nor a symlink leads out; outside them
// the answer is PERMISSION_DENIED naming the setting, the same whether the file exists or not
// (no file-existence oracle); a server without data_dirs reads no path at all.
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

TEST_F(Files, ADataDirThatIsNoDirectoryStopsTheServerAtStart) {
  EXPECT_THROW(Daemon("endpoint: tcp://127.0.0.1:*\ndata_dirs: [" + Data() + "/site/sphere.stl]\n"),
               std::runtime_error);
}

}  // namespace
