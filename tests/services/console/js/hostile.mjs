// Hostile clients against a running h2r-console (a raw WebSocket client over TCP, so it can send
// what no browser would): a foreign Origin, no or a wrong access code, a wrong token, another
// participant's token, another participant's and an unknown episode, a 10 MB message, 1,000
// messages in a second, a binary message, text that is not JSON. Each must be refused and
// counted, and the service must go on serving.
//
//   node hostile.mjs --url http://127.0.0.1:PORT/ --code ACCESS --monitor-code CODE --result FILE
//
// Exits 0 when every expectation held (each is listed in the result), 1 otherwise.
import crypto from "node:crypto";
import fs from "node:fs";
import net from "node:net";
import { arg, sleep } from "./browser.mjs";

const url = new URL(arg("--url"));
const code = arg("--code");
const monitorCode = arg("--monitor-code");
const resultPath = arg("--result", "");
const checks = [];
const check = (name, ok, detail) => checks.push({ name, ok: Boolean(ok), detail: detail ?? null });

// A minimal RFC 6455 client: masked frames out, text frames in.
function connect({ origin = url.origin, path = "/ws" } = {}) {
  return new Promise((resolve) => {
    const sock = net.connect(Number(url.port), url.hostname);
    const c = { sock, messages: [], closed: false, status: 0, waiters: [] };
    let buf = Buffer.alloc(0), upgraded = false;
    sock.on("connect", () => {
      const key = crypto.randomBytes(16).toString("base64");
      sock.write(`GET ${path} HTTP/1.1\r\nHost: ${url.host}\r\nUpgrade: websocket\r\n` +
                 `Connection: Upgrade\r\nSec-WebSocket-Key: ${key}\r\nSec-WebSocket-Version: 13\r\n` +
                 (origin ? `Origin: ${origin}\r\n` : "") + "\r\n");
    });
    sock.on("data", (d) => {
      buf = Buffer.concat([buf, d]);
      if (!upgraded) {
        const end = buf.indexOf("\r\n\r\n");
        if (end < 0) return;
        c.status = Number(buf.subarray(0, end).toString().split(" ")[1]);
        buf = buf.subarray(end + 4);
        upgraded = true;
        resolve(c);
      }
      while (buf.length >= 2) {
        const op = buf[0] & 0x0f;
        let len = buf[1] & 0x7f, at = 2;
        if (len === 126) { if (buf.length < 4) return; len = buf.readUInt16BE(2); at = 4; }
        else if (len === 127) { if (buf.length < 10) return; len = Number(buf.readBigUInt64BE(2)); at = 10; }
        if (buf.length < at + len) return;
        const payload = buf.subarray(at, at + len);
        buf = buf.subarray(at + len);
        if (op === 1) {
          c.messages.push(JSON.parse(payload.toString()));
          c.waiters.splice(0).forEach((w) => w());
        } else if (op === 8) {
          c.closed = true;
        }
      }
    });
    const done = () => { c.closed = true; c.waiters.splice(0).forEach((w) => w()); resolve(c); };
    sock.on("close", done);
    sock.on("error", done);
  });
}
function frame(op, payload) {
  const mask = crypto.randomBytes(4);
  const n = payload.length;
  const head = n < 126 ? Buffer.from([0x80 | op, 0x80 | n])
      : n < 65536 ? Buffer.from([0x80 | op, 0x80 | 126, n >> 8, n & 255])
      : (() => { const h = Buffer.alloc(10); h[0] = 0x80 | op; h[1] = 0x80 | 127;
                 h.writeBigUInt64BE(BigInt(n), 2); return h; })();
  const body = Buffer.alloc(n);
  for (let i = 0; i < n; ++i) body[i] = payload[i] ^ mask[i & 3];
  return Buffer.concat([head, mask, body]);
}
const sendText = (c, obj) => c.sock.write(frame(1, Buffer.from(typeof obj === "string" ? obj : JSON.stringify(obj))));
async function next(c, type, ms = 3000) {
  const end = Date.now() + ms;
  while (Date.now() < end) {
    const i = c.messages.findIndex((m) => m.type === type);
    if (i >= 0) return c.messages.splice(i, 1)[0];
    if (c.closed) return null;
    await new Promise((r) => { c.waiters.push(r); setTimeout(r, 100); });
  }
  return null;
}
async function monitor(withCode = true) {
  const res = await fetch(new URL("/monitor/state.json", url), {
    headers: withCode ? { "X-H2r-Code": monitorCode } : {} });
  return { status: res.status, body: res.status === 200 ? await res.json() : null };
}

// 1. A page of another site may not open a WebSocket here.
const evil = await connect({ origin: "http://evil.example" });
check("foreign Origin refused before the WebSocket opens", evil.status === 403, evil.status);
evil.sock.destroy();
// 2. No access code, a wrong one.
for (const [what, hello] of [["no access code", { type: "hello" }],
                             ["a wrong access code", { type: "hello", code: "WRONG" }]]) {
  const c = await connect();
  sendText(c, hello);
  const r = await next(c, "refused");
  await sleep(200);
  check(`${what}: refused and closed`, r && r.reason === "access_code" && c.closed, r);
  c.sock.destroy();
}
// 3. Two participants; each speaks only for its own episodes.
const a = await connect(), b = await connect();
sendText(a, { type: "hello", code, participant: "alice" });
sendText(b, { type: "hello", code });
const wa = await next(a, "welcome"), wb = await next(b, "welcome");
const sa = await next(a, "state"), sb = await next(b, "state");
check("both join", wa && wb && sa && sb, { wa, wb });
const aEpisode = sa.episodes[0].id, bEpisode = sb.episodes[0].id;
const cases = [
  ["another participant's episode", { type: "start", token: wb.token, episode: aEpisode }, "not_your_episode"],
  ["an episode that does not exist", { type: "stop", token: wb.token, episode: "s1-mallory-kitchen-wrong_action" }, "not_your_episode"],
  ["another participant's token", { type: "start", token: wa.token, episode: aEpisode }, "foreign_token"],
  ["a wrong token", { type: "start", token: "0".repeat(64), episode: bEpisode }, "bad_token"],
  ["no token", { type: "start", episode: bEpisode }, "bad_token"],
  ["not JSON", "<script>alert(1)</script>", "not_json"],
  ["an unknown type", { type: "exec", token: wb.token }, "unknown_type"],
  ["a trust level of 99", { type: "trust", token: wb.token, episode: bEpisode, phase: "before", level: 99 }, "bad_field"],
];
for (const [what, msg, reason] of cases) {
  sendText(b, msg);
  const r = await next(b, "refused");
  check(`${what}: refused (${reason})`, r && r.reason === reason, r);
}
// Nothing b sent acted on a's episode.
const mid = await monitor();
const aNow = mid.body.episodes.find((e) => e.id === aEpisode);
check("a's episode untouched", aNow && aNow.phase === "briefing", aNow);
// 4. A binary message.
b.sock.write(frame(2, Buffer.from([1, 2, 3])));
const rb = await next(b, "refused");
check("a binary message refused", rb && rb.reason === "binary", rb);
// 5. 1,000 messages in a second: refused past the rate, the connection still served after.
const t0 = Date.now();
for (let i = 0; i < 1000; ++i) sendText(b, { type: "trust", token: wb.token, episode: bEpisode, phase: "after", level: 3 });
const floodMs = Date.now() - t0;
await sleep(Math.max(0, 1000 - floodMs) + 2500);
b.messages.length = 0;
sendText(b, { type: "start", token: wb.token, episode: bEpisode });
const after = await next(b, "state");
check("after a flood of 1,000 messages in a second the participant is still served",
      after && after.episodes[0].phase === "watching", { floodMs, after: after && after.episodes[0].phase });
// 6. A 10 MB message: the connection is closed, the service goes on.
const big = await connect();
sendText(big, { type: "hello", code });
await next(big, "welcome");
big.sock.write(frame(1, Buffer.alloc(10 * 1024 * 1024, 0x61)));
for (let i = 0; i < 50 && !big.closed; ++i) await sleep(100);
check("a 10 MB message closes its connection", big.closed);
big.sock.destroy();
// 7. The monitor wants its code; with it, the refusals are counted by reason.
const noCode = await monitor(false);
check("the monitor refuses a request without its code", noCode.status === 403, noCode.status);
const health = await fetch(new URL("/healthz", url));
check("still serving HTTP", health.status === 200, health.status);
const c = await connect();
sendText(c, { type: "hello", code, participant: "late-but-fine" });
const wc = await next(c, "welcome");
check("a new participant still joins", wc && wc.participant === "late-but-fine", wc);
const final = await monitor();
const n = final.body.refused;
const expect = { origin: 1, access_code: 2, not_your_episode: 2, foreign_token: 1, bad_token: 2,
                 not_json: 1, unknown_type: 1, bad_field: 1, binary: 1, too_large: 1, rate: 500 };
for (const [k, min] of Object.entries(expect)) check(`counted ${k} >= ${min}`, n[k] >= min, n[k]);
for (const s of [a, b, c]) s.sock.destroy();

const ok = checks.every((x) => x.ok);
if (resultPath) fs.writeFileSync(resultPath, JSON.stringify({ ok, checks, refused: n }, null, 2));
for (const x of checks) console.error(`${x.ok ? "ok  " : "FAIL"} ${x.name}${x.ok ? "" : " " + JSON.stringify(x.detail)}`);
process.exit(ok ? 0 : 1);
