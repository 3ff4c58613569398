// The Step protocol's messages ⇄ the domain types: what one side sends, the other reads back
// exactly — including the case the first insp-sim lost (issue 19): a photo that saw nothing is
// a result, present in the request, not an absent one.
#include "insp/wire/convert.h"

#include <gtest/gtest.h>

#include <cmath>

namespace insp::wire {
namespace {

TEST(Convert, AnEmptyPhotoResultIsSentAsAResult) {
  mission::DroneReport r;
  r.photo = geometry::Photo{};  // saw nothing
  v1::StepRequest request;
  ToProto(r, &request);
  // Through the bytes, as the server reads it.
  v1::StepRequest read;
  ASSERT_TRUE(read.ParseFromString(request.SerializeAsString()));
  EXPECT_TRUE(read.has_photo());
  const mission::DroneReport back = FromProto(read);
  ASSERT_TRUE(back.photo.has_value());
  EXPECT_TRUE(back.photo->triangles.empty());
  // And no photo is no photo.
  mission::DroneReport none;
  v1::StepRequest without;
  ToProto(none, &without);
  v1::StepRequest read_without;
  ASSERT_TRUE(read_without.ParseFromString(without.SerializeAsString()));
  EXPECT_FALSE(read_without.has_photo());
  EXPECT_FALSE(FromProto(read_without).photo.has_value());
}

TEST(Convert, AnObstacleRoundTripsExactly) {
  geometry::Ellipsoid e;
  e.centre = geometry::Vec3(1.25, -3.5, 2.0);
  e.radii = geometry::Vec3(0.7, 1.1, 2.3);
  e.rotation = geometry::RotationFromRollPitchYaw(0.3, -0.2, 1.9);
  v1::Ellipsoid m;
  ToProto(e, &m);
  const geometry::Ellipsoid back = FromProto(m, "obstacle 0");
  EXPECT_TRUE(back.SameShapeAs(e));  // bit for bit: the same obstacle on both sides
  // Angles alone (older senders) still read, to rounding.
  m.clear_rotation();
  const geometry::Ellipsoid from_angles = FromProto(m, "obstacle 0");
  EXPECT_LT((from_angles.rotation - e.rotation).cwiseAbs().maxCoeff(), 1e-12);
}

// Scans travel as little-endian float32 triples: the bytes are checked against a hand-packed
// point (1.5 = 0x3FC00000, -2 = 0xC0000000, 0.25 = 0x3E800000), the points come back to float
// precision, and a sensed obstacle's event keeps its name and shape.
TEST(Convert, AScanTravelsAsPackedFloat32AndAnObstacleEventKeepsItsName) {
  mission::DroneReport r;
  geometry::RangeScan scan;
  scan.index = 41;
  scan.time_s = 2.05;
  scan.origin = geometry::Vec3(1, 2, 3);
  scan.points = {geometry::Vec3(1.5, -2.0, 0.25), geometry::Vec3(10.1, -0.3, 7.77)};
  r.scans = {scan};
  v1::StepRequest request;
  ToProto(r, &request);
  const std::string& bytes = request.scans(0).points();
  ASSERT_EQ(bytes.size(), 24u);
  const unsigned char first[12] = {0x00, 0x00, 0xc0, 0x3f, 0x00, 0x00,
                                   0x00, 0xc0, 0x00, 0x00, 0x80, 0x3e};
  for (int i = 0; i < 12; ++i) EXPECT_EQ(static_cast<unsigned char>(bytes[i]), first[i]) << i;
  v1::StepRequest read;
  ASSERT_TRUE(read.ParseFromString(request.SerializeAsString()));
  const mission::DroneReport back = FromProto(read);
  ASSERT_EQ(back.scans.size(), 1u);
  EXPECT_EQ(back.scans[0].index, 41);
  EXPECT_EQ(back.scans[0].time_s, 2.05);
  EXPECT_EQ(back.scans[0].origin, scan.origin);
  ASSERT_EQ(back.scans[0].points.size(), 2u);
  for (size_t k = 0; k < 2; ++k)
    EXPECT_LT((back.scans[0].points[k] - scan.points[k]).norm(), 1e-5);

  mission::Event learned;
  learned.type = mission::Event::Type::kObstacleLearned;
  learned.obstacle.centre = geometry::Vec3(4, 5, 1);
  learned.obstacle.radii = geometry::Vec3(0.5, 0.6, 0.9);
  learned.obstacle.name = "sensed-7";
  v1::Event m;
  ToProto(learned, &m);
  const mission::Event event = FromProto(m);
  EXPECT_EQ(event.obstacle.name, "sensed-7");
  EXPECT_TRUE(event.obstacle.SameShapeAs(learned.obstacle));
}

TEST(Convert, BadScansAreRefusedByName) {
  v1::StepRequest r;
  v1::RangeScan* scan = r.add_scans();
  scan->set_points(std::string(13, '\0'));
  try {
    FromProto(r);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("scan 0 points has 13 bytes"), std::string::npos)
        << e.what();
  }
  std::string nan_point(24, '\0');
  nan_point[12 + 4 + 3] = 0x7f;  // point 1's y: 0x7FC00000, a quiet NaN
  nan_point[12 + 4 + 2] = static_cast<char>(0xc0);
  scan->set_points(nan_point);
  try {
    FromProto(r);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("scan 0 point 1 is not finite"), std::string::npos)
        << e.what();
  }
  scan->set_points(std::string(12 * (kMaxScanPoints + 1), '\0'));
  EXPECT_THROW(FromProto(r), std::invalid_argument);
  scan->set_points({});
  for (int i = 0; i < kMaxScansPerStep; ++i) r.add_scans();
  try {
    FromProto(r);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("17 scans in one step, at most 16"), std::string::npos)
        << e.what();
  }
}

TEST(Convert, BadFieldsAreRefusedByName) {
  v1::Ellipsoid m;
  m.mutable_radii()->set_x(1);
  m.mutable_radii()->set_y(1);
  m.mutable_radii()->set_z(1);
  for (int i = 0; i < 4; ++i) m.add_rotation(0.0);
  try {
    FromProto(m, "obstacle 3");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("obstacle 3 rotation has 4 values"), std::string::npos)
        << e.what();
  }
  m.clear_rotation();
  for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0}) m.add_rotation(v);  // det −1
  EXPECT_THROW(FromProto(m, "obstacle 3"), std::invalid_argument);
  v1::StepRequest r;
  r.mutable_state()->mutable_position()->set_y(NAN);
  try {
    FromProto(r);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("state position"), std::string::npos) << e.what();
  }
}

TEST(Convert, ACommandRoundTrips) {
  mission::DroneCommand c;
  c.input = mpc::Input(24.5, 0.1, -0.2);
  geometry::CameraPose pose;
  pose.position = geometry::Vec3(1, 2, 3);
  pose.yaw = 0.5;
  pose.pitch = 0.25;
  c.photo = pose;
  c.solve_time_s = 0.0031;
  c.fallback = true;
  c.segment = 4;
  c.coverage_gp_pct = 41.5;
  c.score = 12.75;
  mission::Event e;
  e.type = mission::Event::Type::kPhoto;
  e.time_s = 12.5;
  e.segment = 4;
  e.triangles = {7, 9};
  e.pose = pose;
  c.events = {e};
  v1::StepReply reply;
  ToProto(c, &reply);
  reply.add_events()->set_type("log_error");  // the server's own: not an executive event
  const mission::DroneCommand back = FromProto(reply);
  EXPECT_EQ(back.input, c.input);
  ASSERT_TRUE(back.photo.has_value());
  EXPECT_EQ(back.photo->position, pose.position);
  EXPECT_EQ(back.photo->yaw, pose.yaw);
  EXPECT_EQ(back.solve_time_s, c.solve_time_s);
  EXPECT_TRUE(back.fallback);
  EXPECT_FALSE(back.held);
  EXPECT_EQ(back.segment, 4);
  EXPECT_EQ(back.score, 12.75);
  ASSERT_EQ(back.events.size(), 1u);
  EXPECT_EQ(back.events[0].triangles, e.triangles);
  EXPECT_EQ(back.events[0].pose.position, pose.position);
  EXPECT_EQ(back.events[0].time_s, 12.5);
}

}  // namespace
}  // namespace insp::wire
