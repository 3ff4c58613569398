#!/usr/bin/python3
"""An example client of inspectord in Python: a mesh file in, a QGroundControl .plan out.

It does what any client does, in the order a client author needs it (docs/api.md):

  1. connects a ZeroMQ DEALER socket to the server (CURVE when given keys) and asks
     Health/Check with a short timeout, so that a server that is not there is reported in
     seconds, not after the long timeout the planning needs;
  2. World/Create from the mesh file's bytes — sent in World/UploadPart parts first when the
     file is larger than one part — and gets the world's world_id;
  3. Planner/Plan of that world with a camera and distances of its own (PlannerOptions: only
     the options given on the command line are sent; the others keep the server's defaults);
  4. Planner/Export of the plan as a QGC .plan, written to the output file.

Every request is a RequestEnvelope (method, request_id, api_version 1, the serialised request
message as payload) sent as one frame; the reply is a ReplyEnvelope with a gRPC status code.
An error reply ends the run with its code's name and the server's message, which names the
field or the setting at fault:

  inspect_client: Planner/Plan: INVALID_ARGUMENT: planner options: near (1.000000) must be
  > 0 and below far (-1.000000)

Usage (the insp.v1 modules are generated into build/python by the build, target
insp_proto_python; Debian's python3-protobuf and python3-zmq, so /usr/bin/python3):

  PYTHONPATH=build/python /usr/bin/python3 examples/python/inspect_client.py \\
      tcp://127.0.0.1:5555 site.stl site.plan --units cm --fov 75 --far 12 --d-max 5

Exit status: 0 done, 1 an error reply or no reply, 2 bad command line.
"""

import argparse
import json
import math
import os
import sys
import uuid

try:
    import zmq
    from insp.v1 import common_pb2, health_pb2, planner_pb2, world_pb2
except ImportError as e:  # say what is missing and how to get it, not a traceback
    sys.exit(
        f"inspect_client: {e}: run with Debian's /usr/bin/python3 (python3-protobuf, "
        "python3-zmq) and PYTHONPATH=BUILD/python (the build's insp_proto_python target "
        "generates the insp.v1 modules from proto/)"
    )

API_VERSION = 1


class RpcError(Exception):
    """The server answered with an error status: its code and message."""

    def __init__(self, method, code, message):
        super().__init__(f"{method}: {common_pb2.Code.Name(code)}: {message}")
        self.code = code


class Client:
    """Requests in the insp.v1 envelope over a DEALER socket, with the Lazy Pirate pattern:
    no reply within the timeout → a new socket and the same request again, with the same
    request_id. (The server answers a retried request of a mission session from its cache;
    the methods used here are safe to run again: the same mesh is the same world, and a
    second Plan is only a second plan.)"""

    def __init__(self, endpoint, timeout_s=60.0, retries=2, curve=None):
        self.endpoint, self.timeout_s, self.retries, self.curve = endpoint, timeout_s, retries, curve
        self.context = zmq.Context.instance()
        self.prefix = uuid.uuid4().hex[:12]
        self.count = 0
        self.socket = None
        self._connect()

    def _connect(self):
        if self.socket is not None:
            self.socket.close(linger=0)
        self.socket = self.context.socket(zmq.DEALER)
        self.socket.setsockopt(zmq.LINGER, 0)
        if self.curve:  # CurveZMQ: the server's public key, this client's key pair (Z85)
            server_public, public, secret = self.curve
            self.socket.curve_serverkey = server_public.encode()
            self.socket.curve_publickey = public.encode()
            self.socket.curve_secretkey = secret.encode()
        self.socket.connect(self.endpoint)

    def call(self, method, request, reply_type, timeout_s=None, retries=None):
        """Calls `method` ("/insp.v1.World/Create"); returns the reply message, raises
        RpcError for an error status and TimeoutError when no reply came."""
        self.count += 1
        envelope = common_pb2.RequestEnvelope(
            method=method,
            request_id=f"{self.prefix}-{self.count}",
            api_version=API_VERSION,
            payload=request.SerializeToString(),
        )
        frame = envelope.SerializeToString()
        timeout_ms = int(1000 * (timeout_s or self.timeout_s))
        retries = self.retries if retries is None else retries
        for attempt in range(retries + 1):
            if attempt > 0:
                self._connect()
            self.socket.send(frame)
            while self.socket.poll(timeout_ms, zmq.POLLIN):
                reply = common_pb2.ReplyEnvelope()
                reply.ParseFromString(self.socket.recv_multipart()[-1])
                if reply.request_id not in (envelope.request_id, ""):
                    continue  # a late reply to an earlier attempt's request
                if reply.code != common_pb2.OK:
                    raise RpcError(method.rsplit(".", 1)[-1], reply.code, reply.message)
                message = reply_type()
                message.ParseFromString(reply.payload)
                return message
        hint = " (with CURVE: is this client's key among the server's curve_clients?)"
        raise TimeoutError(f"no reply from {self.endpoint} to {method} after "
                           f"{retries + 1} attempts of {timeout_ms / 1000:g} s"
                           + (hint if self.curve else ""))


def curve_keys(server_key, key_file):
    """(server public, own public, own secret) from `insp keys new` files, or None."""
    if not server_key and not key_file:
        return None
    if not (server_key and key_file):
        raise ValueError("CURVE needs both --server-key and --key")

    def read(path):  # lines "public KEY" and "secret KEY" (Z85, 40 characters)
        keys = {}
        with open(path) as f:
            for line in f:
                fields = line.split()
                if len(fields) == 2 and fields[0] in ("public", "secret"):
                    keys[fields[0]] = fields[1]
        return keys

    server = server_key if len(server_key) == 40 and not os.path.exists(server_key) else read(
        server_key).get("public")
    own = read(key_file)
    if not server or "secret" not in own:
        raise ValueError("--server-key needs a Z85 key or a .pub file, --key a .key file")
    return server, own["public"], own["secret"]


def create_world(client, mesh_path, units, up_axis, part_bytes):
    """World/Create from the file's bytes: inline when they fit in one part, else uploaded
    first in World/UploadPart parts and named by their upload_id."""
    with open(mesh_path, "rb") as f:
        data = f.read()
    mesh = world_pb2.LoadMeshRequest(
        format=os.path.splitext(mesh_path)[1].lstrip(".").lower() or "stl",
        name=os.path.basename(mesh_path),  # else the server's temporary file's name
        units=units or "",
        up_axis=up_axis or "",
    )
    if len(data) <= part_bytes:
        mesh.data = data
    else:
        upload_id = "mesh-" + uuid.uuid4().hex
        for offset in range(0, len(data), part_bytes):
            part = world_pb2.UploadPartRequest(
                upload_id=upload_id, offset=offset, data=data[offset:offset + part_bytes])
            received = client.call("/insp.v1.World/UploadPart", part,
                                   world_pb2.UploadPartReply).received
            if received != offset + len(part.data):
                raise RuntimeError(f"upload {upload_id}: the server holds {received} bytes, "
                                   f"not {offset + len(part.data)}")
        mesh.upload_id = upload_id
        print(f"uploaded {len(data)} bytes in {-(-len(data) // part_bytes)} parts")
    return client.call("/insp.v1.World/Create", world_pb2.CreateWorldRequest(mesh=mesh),
                       world_pb2.WorldInfo)


def planner_options(args):
    """The options given on the command line, in the API's units (m, rad); an option not
    given is not set, so that the server's default holds (the fields are `optional`)."""
    o = planner_pb2.PlannerOptions()
    degrees = {"fov": "vertical_fov_rad", "incidence": "max_incidence_rad"}
    metres = {"aspect": "aspect", "near": "near_m", "far": "far_m", "d_min": "d_min_m",
              "d_max": "d_max_m", "cell": "cell_m", "time_budget": "time_budget_s"}
    for arg, field in degrees.items():
        if getattr(args, arg) is not None:
            setattr(o, field, math.radians(getattr(args, arg)))
    for arg, field in metres.items():
        if getattr(args, arg) is not None:
            setattr(o, field, getattr(args, arg))
    if args.min_views is not None:
        o.min_views = args.min_views
    if args.candidates is not None:
        o.candidates = {"surface": planner_pb2.CANDIDATES_SURFACE,
                        "grid": planner_pb2.CANDIDATES_GRID}[args.candidates]
    return o


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("endpoint", help="inspectord's endpoint, e.g. tcp://127.0.0.1:5555")
    p.add_argument("mesh", help="the mesh file to inspect (stl, obj, ply, off, glb, ...)")
    p.add_argument("out", help="the QGroundControl .plan file to write")
    p.add_argument("--units", help="units of the mesh file: m, cm, mm, in, ft [m]")
    p.add_argument("--up-axis", help="up axis of the mesh file: auto, x, y, z [auto]")
    camera = p.add_argument_group("camera and planner (server defaults when not given)")
    camera.add_argument("--fov", type=float, help="vertical field of view, deg [60]")
    camera.add_argument("--aspect", type=float, help="image width / height [1.78]")
    camera.add_argument("--near", type=float, help="camera near plane, m [1]")
    camera.add_argument("--far", type=float, help="camera far plane, m [10]")
    camera.add_argument("--incidence", type=float, help="largest incidence angle, deg [60]")
    camera.add_argument("--d-min", type=float, help="closest view to the mesh, m [1]")
    camera.add_argument("--d-max", type=float, help="furthest view from the mesh, m [6]")
    camera.add_argument("--cell", type=float,
                        help="candidate grid spacing; surface patches are two cells, m [1]")
    camera.add_argument("--candidates", choices=["surface", "grid"],
                        help="candidate viewpoints from the surface or the workspace grid [surface]")
    camera.add_argument("--min-views", type=int, help="distinct views per triangle [1]")
    camera.add_argument("--time-budget", type=float, help="planning time budget, s [600]")
    p.add_argument("--home-lat", type=float,
                   help="latitude of the mesh's origin, deg, with --home-lon [the server's, 52.0]")
    p.add_argument("--home-lon", type=float,
                   help="longitude of the mesh's origin, deg [4.37]")
    p.add_argument("--home-alt", type=float, default=0.0,
                   help="altitude of the mesh's origin above the WGS-84 ellipsoid, m [0]")
    p.add_argument("--plan-json", help="also write the plan (insp-plan JSON) to this file")
    p.add_argument("--part-bytes", type=int, default=4 << 20,
                   help="upload a mesh larger than this in parts of this size [4 MiB]")
    p.add_argument("--timeout", type=float, default=900.0,
                   help="seconds to wait for a reply (a plan takes up to its time budget) [900]")
    p.add_argument("--server-key", help="CURVE: the server's public key (Z85 or .pub file)")
    p.add_argument("--key", help="CURVE: this client's .key file (insp keys new)")
    args = p.parse_args(argv)
    if args.part_bytes < 1:
        p.error("--part-bytes must be >= 1")
    if (args.home_lat is None) != (args.home_lon is None):
        p.error("--home-lat and --home-lon go together")
    try:
        curve = curve_keys(args.server_key, args.key)
    except (OSError, ValueError) as e:
        p.error(str(e))

    client = Client(args.endpoint, timeout_s=args.timeout, curve=curve)
    try:
        health = client.call("/insp.v1.Health/Check", health_pb2.HealthCheckRequest(),
                             health_pb2.HealthCheckReply, timeout_s=5.0, retries=1)
        if health.api_version != API_VERSION:
            raise RuntimeError(f"the server speaks API {health.api_version}, not {API_VERSION}")
        world = create_world(client, args.mesh, args.units, args.up_axis, args.part_bytes)
        print(f"world {world.world_id} '{world.name}': {world.triangles} triangles, "
              f"{world.surface_area_m2:.1f} m², closed: {str(world.closed).lower()}")
        plan = client.call(
            "/insp.v1.Planner/Plan",
            planner_pb2.PlanRequest(world_id=world.world_id, options=planner_options(args)),
            planner_pb2.PlanReply)
        camera = json.loads(plan.plan_json)["options"]["camera"]
        print(f"plan {plan.plan_id}: {plan.viewpoints} viewpoints, tour "
              f"{plan.tour_length_m:.1f} m, coverage {plan.coverage_mesh_pct:.1f} %, "
              f"camera {camera['vertical_fov_deg']:g}° × {camera['aspect']:g}, "
              f"{camera['near_m']:g}–{camera['far_m']:g} m, {plan.planning_time_s:.2f} s")
        if args.plan_json:
            with open(args.plan_json, "w") as f:
                f.write(plan.plan_json)
        export = planner_pb2.ExportRequest(plan_id=plan.plan_id, format="qgc")
        if args.home_lat is not None:  # else the server's default origin
            export.home_latitude_deg = args.home_lat
            export.home_longitude_deg = args.home_lon
            export.home_altitude_m = args.home_alt
        exported = client.call("/insp.v1.Planner/Export", export, planner_pb2.ExportReply)
        with open(args.out, "w") as f:
            f.write(exported.text)
        items = json.loads(exported.text)["mission"]["items"]
        print(f"wrote {args.out}: {len(items)} mission items")
    except (RpcError, TimeoutError, OSError, RuntimeError) as e:
        print(f"inspect_client: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
