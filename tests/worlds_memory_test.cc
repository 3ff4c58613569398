// Worlds are freed (issue 14): 50 worlds created from uploaded meshes and deleted, some of them
// planned, leave inspectord's resident memory within 10 % of where it was after a warm-up — while
// holding five of them at once it is clearly above that (so a leak would show).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iostream>

#include "insp/v1/planner.pb.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"
#include "support.h"

namespace {

namespace v1 = insp::v1;
using insp::client::RpcClient;
using insp::test::Daemon;

// A closed torus (major radius R, minor 3 m, 10 m above the ground) as a binary STL of
// 2·nu·nv triangles: each R is other content, so each is its own world (no dedup).
std::string TorusStl(double R, int nu, int nv) {
  auto point = [&](int i, int j) {
    const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
    return std::array<float, 3>{static_cast<float>((R + 3 * std::cos(v)) * std::cos(u)),
                                static_cast<float>((R + 3 * std::cos(v)) * std::sin(u)),
                                static_cast<float>(3 * std::sin(v) + 10)};
  };
  const uint32_t n = 2u * static_cast<uint32_t>(nu * nv);
  std::string stl(80, '\0');
  stl.append(reinterpret_cast<const char*>(&n), 4);
  auto triangle = [&](const std::array<float, 3>& a, const std::array<float, 3>& b,
                      const std::array<float, 3>& c) {
    const float normal[3] = {0, 0, 0};  // the loader computes its own
    stl.append(reinterpret_cast<const char*>(normal), 12);
    for (const auto* p : {&a, &b, &c}) stl.append(reinterpret_cast<const char*>(p->data()), 12);
    stl.append(2, '\0');
  };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const auto a = point(i, j), b = point(i + 1, j), c = point(i + 1, j + 1), d = point(i, j + 1);
      triangle(a, b, c);
      triangle(a, c, d);
    }
  return stl;
}

// kB of VmRSS of a process (/proc/PID/status).
double RssKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string key; in >> key;) {
    if (key == "VmRSS:") {
      double kb = 0.0;
      in >> kb;
      return kb;
    }
  }
  throw std::runtime_error("no VmRSS for process " + std::to_string(pid));
}

TEST(WorldsMemory, FiftyWorldsCreatedAndDeletedLeaveResidentMemoryWithinTenPercent) {
  // No solver hosts: only the server's own process holds worlds and plans. One worker: each
  // worker thread has its own allocator arena, and which workers a loaded machine hands the
  // requests to would otherwise decide how many arenas the warm-up grew (a fresh worker's arena
  // mid-loop read as +11 % once under a parallel ctest); a leaked world is a leak on any.
  Daemon server(
      "endpoint: tcp://127.0.0.1:*\nws_endpoint: ws://127.0.0.1:*\n"
      "pub_endpoint: tcp://127.0.0.1:*\nsolver_hosts: 0\nmax_worlds: 16\nworkers: 1\n");
  RpcClient rpc(server.endpoint(), 120.0, 0);
  constexpr int kHeld = 5;            // worlds held at once in a round
  constexpr int kRounds = 10;         // 50 worlds
  constexpr int kNu = 100, kNv = 80;  // 16 000 triangles
  int created = 0, planned = 0;
  // One round: kHeld tori created (each other content), the first planned in every other
  // round, then all deleted; returns the RSS while all are held.
  auto round = [&](int r) {
    std::vector<uint64_t> ids;
    for (int k = 0; k < kHeld; ++k) {
      v1::CreateWorldRequest create;
      create.mutable_mesh()->set_data(TorusStl(10.0 + 0.01 * (r * kHeld + k), kNu, kNv));
      create.mutable_mesh()->set_format("stl");
      v1::WorldInfo info;
      rpc.Call("/insp.v1.World/Create", create, &info, 120.0);
      EXPECT_EQ(info.triangles(), 2 * kNu * kNv);
      ids.push_back(info.world_id());
      ++created;
    }
    if (r % 2 == 0) {
      v1::PlanRequest plan;
      plan.set_world_id(ids.front());
      plan.mutable_options()->set_cell_m(4.0);  // coarse: the plan is freed, not judged
      v1::PlanReply plan_reply;
      rpc.Call("/insp.v1.Planner/Plan", plan, &plan_reply, 120.0);
      EXPECT_GT(plan_reply.viewpoints(), 0);
      ++planned;
    }
    const double held_kb = RssKb(server.pid());
    for (uint64_t id : ids) {
      v1::DeleteWorldRequest del;
      del.set_world_id(id);
      v1::DeleteWorldReply deleted;
      rpc.Call("/insp.v1.World/Delete", del, &deleted);
    }
    return held_kb;
  };
  // Warm-up: allocator arenas, worker threads and lazy initialisation are in the baseline, not
  // counted as growth.
  round(-2);
  const double baseline_kb = RssKb(server.pid());
  created = planned = 0;
  double peak_kb = 0.0;
  for (int r = 0; r < kRounds; ++r) peak_kb = std::max(peak_kb, round(r));
  const double end_kb = RssKb(server.pid());
  std::cout << "inspectord VmRSS: baseline " << baseline_kb / 1024 << " MB, peak holding " << kHeld
            << " worlds " << peak_kb / 1024 << " MB, end " << end_kb / 1024 << " MB after "
            << created << " worlds (" << planned << " planned)" << std::endl;
  EXPECT_EQ(created, kHeld * kRounds);
  EXPECT_EQ(planned, kRounds / 2);
  // Not vacuous: one world takes more than the tolerance, so leaking any one of the 50 fails.
  EXPECT_GT((peak_kb - baseline_kb) / kHeld, 0.10 * baseline_kb);
  EXPECT_LT(std::abs(end_kb - baseline_kb), 0.10 * baseline_kb);
  // Deleted means deleted.
  v1::ListWorldsReply list;
  rpc.Call("/insp.v1.World/List", v1::ListWorldsRequest{}, &list);
  EXPECT_EQ(list.worlds_size(), 0);
}

}  // namespace
