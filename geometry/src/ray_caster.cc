#include "insp/geometry/ray_caster.h"

#include <embree3/rtcore.h>

#include <array>
#include <limits>
#include <stdexcept>
#include <string>

namespace insp::geometry {

namespace {

// The device's error, read once (reading clears it); empty when there is none.
std::string DeviceError(RTCDevice device) {
  const RTCError error = rtcGetDeviceError(device);
  switch (error) {
    case RTC_ERROR_NONE:
      return "";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "unsupported CPU";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "invalid argument";
    default:
      return "error " + std::to_string(static_cast<int>(error));
  }
}

// A sight line ends on its target triangle (the ray's id): a hit on it does not occlude, however
// far single precision puts it from the target point.
void IgnoreTarget(const RTCFilterFunctionNArguments* args) {
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != 0 &&
        RTCHitN_primID(args->hit, args->N, i) == RTCRayN_id(args->ray, args->N, i))
      args->valid[i] = 0;
  }
}

}  // namespace

struct RayCaster::Impl {
  const TriangleMesh& mesh;
  Vec3 offset;  // the mesh's bounding-box centre: Embree's coordinates are relative to it
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;

  explicit Impl(const TriangleMesh& m) : mesh(m) {
    const Box& box = mesh.bounding_box();
    offset = mesh.empty() ? Vec3::Zero() : Vec3(0.5 * (box.min + box.max));
    // One thread: the BVH is built on the caller's thread; queries run on the callers' own.
    device = rtcNewDevice("threads=1");
    if (device == nullptr) throw std::runtime_error("Embree: no device (rtcNewDevice failed)");
    scene = rtcNewScene(device);
    // Robust traversal: a ray through a shared edge or vertex hits one of its triangles (the
    // mesh is watertight to the rays as it is to CGAL's exact test).
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
    if (!mesh.empty()) {
      RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                            RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                            mesh.vertices().size()));
      auto* f = static_cast<unsigned*>(
          rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                  3 * sizeof(unsigned), mesh.faces().size()));
      if (v == nullptr || f == nullptr) {
        const std::string why = DeviceError(device);
        rtcReleaseGeometry(geometry);
        Release();
        throw std::runtime_error("Embree: mesh buffers not allocated (" + why + ")");
      }
      for (size_t i = 0; i < mesh.vertices().size(); ++i) {
        const Vec3 p = mesh.vertices()[i] - offset;
        for (int k = 0; k < 3; ++k) v[3 * i + static_cast<size_t>(k)] = static_cast<float>(p[k]);
      }
      for (size_t i = 0; i < mesh.faces().size(); ++i) {
        for (int k = 0; k < 3; ++k)
          f[3 * i + static_cast<size_t>(k)] = static_cast<unsigned>(mesh.faces()[i][k]);
      }
      rtcSetGeometryOccludedFilterFunction(geometry, IgnoreTarget);
      rtcCommitGeometry(geometry);
      rtcAttachGeometry(scene, geometry);
      rtcReleaseGeometry(geometry);
    }
    rtcCommitScene(scene);
    if (const std::string why = DeviceError(device); !why.empty()) {
      Release();
      throw std::runtime_error("Embree: scene not built (" + why + ")");
    }
  }
  ~Impl() { Release(); }

  void Release() {
    if (scene != nullptr) rtcReleaseScene(scene);
    if (device != nullptr) rtcReleaseDevice(device);
    scene = nullptr;
    device = nullptr;
  }

  // The sight line viewer → point on triangle `target` (-1: none) as a ray of unit parameter at
  // the point, ending kTargetTolerance before it.
  void MakeRay(const Vec3& viewer, const Vec3& point, int target, RTCRay* ray) const {
    const Vec3 o = viewer - offset;
    const Vec3 d = point - viewer;
    ray->org_x = static_cast<float>(o.x());
    ray->org_y = static_cast<float>(o.y());
    ray->org_z = static_cast<float>(o.z());
    ray->dir_x = static_cast<float>(d.x());
    ray->dir_y = static_cast<float>(d.y());
    ray->dir_z = static_cast<float>(d.z());
    ray->tnear = 0.0f;
    ray->tfar = static_cast<float>(1.0 - kTargetTolerance);
    ray->time = 0.0f;
    ray->mask = 0xFFFFFFFFu;
    ray->id = target < 0 ? RTC_INVALID_GEOMETRY_ID : static_cast<unsigned>(target);
    ray->flags = 0;
  }
};

RayCaster::RayCaster(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>(mesh)) {}
RayCaster::~RayCaster() = default;

bool RayCaster::PointVisible(const Vec3& point, const Vec3& viewer, int target) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  impl_->MakeRay(viewer, point, target, &ray);
  rtcOccluded1(impl_->scene, &context, &ray);
  // Embree sets tfar to -inf on a hit.
  return ray.tfar >= 0.0f;
}

bool RayCaster::PointVisibleWithSlack(const Vec3& point, const Vec3& viewer,
                                      double slack_m) const {
  const double length = (point - viewer).norm();
  if (!(length > slack_m)) return true;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  impl_->MakeRay(viewer, point, -1, &ray);
  const double end = 1.0 - kTargetTolerance - slack_m / length;
  if (!(end > 0.0)) return true;
  ray.tfar = static_cast<float>(end);
  rtcOccluded1(impl_->scene, &context, &ray);
  return ray.tfar >= 0.0f;
}

void RayCaster::TrianglesVisible(std::span<const Ellipsoid> obstacles, std::span<const int> ids,
                                 const Vec3& viewer, double pull,
                                 std::vector<uint8_t>* visible) const {
  const TriangleMesh& mesh = impl_->mesh;
  visible->assign(ids.size(), 0);
  // Four sight lines per triangle, those an obstacle blocks left out (the triangle is hidden).
  std::vector<RTCRay> rays;
  std::vector<int> owner;  // index into ids of each ray
  rays.reserve(4 * ids.size());
  owner.reserve(4 * ids.size());
  for (size_t i = 0; i < ids.size(); ++i) {
    const Triangle& t = mesh.triangle(ids[i]);
    const std::array<Vec3, 4> samples = {t.centroid, t.a + pull * (t.centroid - t.a),
                                         t.b + pull * (t.centroid - t.b),
                                         t.c + pull * (t.centroid - t.c)};
    bool blocked = false;
    for (const Ellipsoid& e : obstacles) {
      for (const Vec3& q : samples) blocked = blocked || e.SegmentIntersects(viewer, q);
      if (blocked) break;
    }
    if (blocked) continue;
    (*visible)[i] = 1;
    for (const Vec3& q : samples) {
      rays.emplace_back();
      impl_->MakeRay(viewer, q, ids[i], &rays.back());
      owner.push_back(static_cast<int>(i));
    }
  }
  if (rays.empty()) return;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;  // one origin: a coherent stream
  rtcOccluded1M(impl_->scene, &context, rays.data(), static_cast<unsigned>(rays.size()),
                sizeof(RTCRay));
  for (size_t r = 0; r < rays.size(); ++r) {
    if (!(rays[r].tfar >= 0.0f)) (*visible)[static_cast<size_t>(owner[r])] = 0;
  }
}

}  // namespace insp::geometry
