# inspectord's default configuration (every key can also be given as a flag).
endpoint: tcp://127.0.0.1:5555     # loopback only by default
ws_endpoint: ws://127.0.0.1:5556   # browsers (ZWS2.0); loopback unless allow_remote_ws: true
pub_endpoint: tcp://127.0.0.1:5557 # telemetry for viewers, topic "telemetry.SESSION"
workers: 4
session_idle_s: 300
fleet_lost_after_s: 10         # a fleet's drone silent this long while others wait for it is lost
max_message_bytes: 67108864
max_sessions: 64
max_sessions_per_client: 16    # a client: its CURVE key, else its address (one for all of loopback)
max_in_flight_per_session: 2   # a session's Steps (and ReportObstacles) served at once; viewers not counted
max_mesh_triangles: 5000000
# Directories whose files a request may name by path (World/LoadMesh path); none by default:
# clients upload their meshes. realpath-checked, so no '..' or symlink leads out.
data_dirs: []
max_missions: 16               # flying at once; more get RESOURCE_EXHAUSTED (bench: 16 on 2 cores)
take_off_spacing_s: 0.25       # missions started together take off this far apart (a drone at rest hovers until then)
solver_hosts: -1               # MPC solver processes: -1 one per core, 0 in the server process
# CURVE on the tcp endpoint (keys: insp keys new NAME); the ws endpoint stays plain:
# curve_key_file: /etc/inspectord/server.key
# curve_clients: [/etc/inspectord/clients/alice.pub]
heartbeat_ms: 2000
# SIGTERM: new and queued requests are refused UNAVAILABLE, those being served get this long to
# be answered (below systemd's TimeoutStopSec, 90 s by default).
shutdown_grace_s: 30
# The durable mission log (SQLite; WAL, synchronous=FULL): photos, segments, obstacles, the
# infeasible; after a crash or restart `insp mission list` shows interrupted missions and
# `insp-sim --resume MISSION` (Mission/Resume) flies them on. The service's StateDirectory:
mission_log: /var/lib/inspectord/missions.db
