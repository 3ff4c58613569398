# inspectord's default configuration (every key can also be given as a flag).
endpoint: tcp://127.0.0.1:5555     # loopback only by default
ws_endpoint: ws://127.0.0.1:5556   # browsers (ZWS2.0); loopback unless allow_remote_ws: true
pub_endpoint: tcp://127.0.0.1:5557 # telemetry for viewers, topic "telemetry.SESSION"
workers: 4
session_idle_s: 300
max_message_bytes: 67108864
max_sessions: 64
heartbeat_ms: 2000
