// inspectord's API from the browser, straight over ZeroMQ: libzmq's ws transport (ZWS2.0) on
// inspectord's ROUTER socket, protobuf envelopes decoded with protobufjs from the .proto files
// the server is built from. No bridge process.
//
// ZWS2.0 framing: one WebSocket binary message per ZMTP frame, its first byte the flags
// (1 = more frames follow, 2 = command). There is no mechanism handshake: each side's first
// message is its routing id (ours is empty), then come messages. ZMTP heartbeats would be
// PING commands ("\x04PING", TTL, context), answered with "\x04PONG" and the same context
// (inspectord turns them off on its ws endpoint: libzmq 4.3.4 aborts pinging a ZWS2.0 peer).

const MORE = 1;
const COMMAND = 2;
const PING = [4, 0x50, 0x49, 0x4e, 0x47];  // "\x04PING"
const PONG = [4, 0x50, 0x4f, 0x4e, 0x47];  // "\x04PONG"

function startsWith(bytes, prefix) {
  return bytes.length >= prefix.length && prefix.every((b, i) => bytes[i] === b);
}

/** One ZWS2.0 connection: whole single-frame messages in and out. */
export class ZwsSocket {
  constructor(url) {
    this.url = url;
    this.onmessage = () => {};
    this.onclose = () => {};
  }

  /** Resolves once the server's routing id has arrived (the connection is usable). */
  open(timeoutMs = 5000) {
    return new Promise((resolve, reject) => {
      const ws = new WebSocket(this.url, ['ZWS2.0']);
      ws.binaryType = 'arraybuffer';
      let greeted = false;
      let parts = [];
      const timer = setTimeout(() => {
        ws.close();
        reject(new Error(`no ZWS2.0 answer from ${this.url} within ${timeoutMs} ms`));
      }, timeoutMs);
      ws.onopen = () => ws.send(new Uint8Array([0]));  // our routing id: none
      ws.onerror = () => reject(new Error(`cannot connect to ${this.url}`));
      ws.onclose = () => {
        clearTimeout(timer);
        if (!greeted) reject(new Error(`${this.url} closed the connection`));
        this.onclose();
      };
      ws.onmessage = (event) => {
        const data = new Uint8Array(event.data);
        if (data.length === 0) return;
        const flags = data[0];
        const body = data.subarray(1);
        if (flags & COMMAND) {
          if (startsWith(body, PING)) {
            const context = body.subarray(PING.length + 2);  // after the 2-byte TTL
            const pong = new Uint8Array(1 + PONG.length + context.length);
            pong.set([COMMAND, ...PONG]);
            pong.set(context, 1 + PONG.length);
            ws.send(pong);
          }
          return;
        }
        if (!greeted) {  // the server's routing id
          greeted = true;
          clearTimeout(timer);
          this.ws = ws;
          resolve(this);
          return;
        }
        parts.push(body);
        if (flags & MORE) return;
        const message = parts.length === 1 ? parts[0] : concat(parts);
        parts = [];
        this.onmessage(message);
      };
    });
  }

  send(bytes) {
    const frame = new Uint8Array(bytes.length + 1);
    frame[0] = 0;
    frame.set(bytes, 1);
    this.ws.send(frame);
  }

  close() {
    if (this.ws) this.ws.close();
  }
}

function concat(parts) {
  const out = new Uint8Array(parts.reduce((n, p) => n + p.length, 0));
  let at = 0;
  for (const p of parts) {
    out.set(p, at);
    at += p.length;
  }
  return out;
}

/** Loads the API's .proto files (served under `base`) with field names as in the files. */
export async function loadApi(protobuf, base = 'proto/') {
  const root = new protobuf.Root();
  root.resolvePath = (origin, target) => base + target;
  await root.load(
      ['insp/v1/common.proto', 'insp/v1/world.proto', 'insp/v1/planner.proto',
       'insp/v1/mission.proto', 'insp/v1/health.proto'],
      {keepCase: true});
  root.resolveAll();
  return root;
}

/** An error reply: `code` is the gRPC status name, `message` the server's explanation. */
export class RpcError extends Error {
  constructor(method, code, message) {
    super(`${method}: ${code}: ${message}`);
    this.code = code;
    this.serverMessage = message;
  }
}

/** Calls by method path ("/insp.v1.Mission/Watch"); request and reply types come from the
 *  service definitions. Requests are matched to replies by request_id. */
export class Rpc {
  constructor(root, socket) {
    this.root = root;
    this.socket = socket;
    this.session = '';
    this.pending = new Map();
    this.nextId = 1;
    this.prefix = Math.random().toString(36).slice(2, 10);
    this.RequestEnvelope = root.lookupType('insp.v1.RequestEnvelope');
    this.ReplyEnvelope = root.lookupType('insp.v1.ReplyEnvelope');
    this.Code = root.lookupEnum('insp.v1.Code');
    socket.onmessage = (bytes) => this.receive(bytes);
    socket.onclose = () => {
      for (const [, p] of this.pending) p.reject(new Error('connection to inspectord closed'));
      this.pending.clear();
    };
  }

  types(method) {
    const m = /^\/([\w.]+)\/(\w+)$/.exec(method);
    const service = m && this.root.lookupService(m[1]);
    const rpc = service && service.methods[m[2]];
    if (!rpc) throw new Error(`no method ${method} in the API`);
    return [rpc.resolvedRequestType, rpc.resolvedResponseType];
  }

  call(method, request = {}, {timeoutMs = 30000, session = this.session} = {}) {
    const [RequestType, ReplyType] = this.types(method);
    let message;
    try {
      message = RequestType.fromObject(request);  // enum names or numbers, typed arrays
    } catch (err) {
      return Promise.reject(new Error(`${method}: bad request: ${err.message}`));
    }
    const problem = RequestType.verify(message);
    if (problem) return Promise.reject(new Error(`${method}: bad request: ${problem}`));
    const requestId = `${this.prefix}-${this.nextId++}`;
    const envelope = this.RequestEnvelope.create({
      method,
      request_id: requestId,
      session,
      api_version: 1,
      payload: RequestType.encode(message).finish(),
    });
    return new Promise((resolve, reject) => {
      const timer = setTimeout(() => {
        this.pending.delete(requestId);
        reject(new Error(`${method}: no reply within ${timeoutMs / 1000} s`));
      }, timeoutMs);
      this.pending.set(requestId, {
        method,
        ReplyType,
        resolve: (v) => (clearTimeout(timer), resolve(v)),
        reject: (e) => (clearTimeout(timer), reject(e)),
      });
      this.socket.send(this.RequestEnvelope.encode(envelope).finish());
    });
  }

  receive(bytes) {
    let reply;
    try {
      reply = this.ReplyEnvelope.decode(bytes);
    } catch (err) {
      console.error('undecodable reply from inspectord', err);
      return;
    }
    const p = this.pending.get(reply.request_id);
    if (!p) return;  // timed out already
    this.pending.delete(reply.request_id);
    if (reply.code !== 0) {
      p.reject(new RpcError(p.method, this.Code.valuesById[reply.code] || reply.code,
                            reply.message));
      return;
    }
    const message = p.ReplyType.decode(reply.payload);
    p.resolve(p.ReplyType.toObject(message, {longs: Number, defaults: true, arrays: true}));
  }
}
