// Scripted participants in real browsers (Debian's chromium-headless-shell via puppeteer-core)
// against a running `h2r study --console`. Each joins, starts its episodes, watches the live
// view, waits for the mistake, stops the robot (button, space bar or by starting to type),
// rates its trust before, types a reminder in words of its own, answers the robot's question
// when it asks one, waits for the outcome and rates its trust after.
//
//   node participants.mjs --url http://127.0.0.1:PORT/ --people 2 --shots DIR --result FILE
//
// The first participant enters its own id ("ada-lovelace"); the second is given one, writes
// markup into its first reminder (it must show as text) and tries to act on the first one's
// episodes (refused). Writes what each did (words, ratings, frames, refusals) as JSON to
// --result; exits 0 when every participant finished every episode, 1 otherwise.
import fs from "node:fs";
import path from "node:path";
import { launch, CHROMIUM, sleep, arg } from "./browser.mjs";

const url = arg("--url");
const people = Number(arg("--people", "1"));
const shots = arg("--shots", "");
const resultPath = arg("--result", "");
const monitorCode = arg("--monitor-code", "");
const deadline = Date.now() + Number(arg("--timeout-s", "780")) * 1000;

const HOSTILE = "<script>window.__pwned = 1</script><img src=x onerror=\"window.__pwned = 2\">";

// Words of the participant's own, made from what the page told them (not the generator's).
function wordsFor(view, person, second) {
  const b = view.briefing;
  const looks = (/is the (.+?);/.exec(b) || [])[1] || "one I said";
  const bin = /reject bin/.test(b) ? "reject bin" : "other bin";
  const side = (/on your (left|right)/.exec(b) || [])[1];
  let w;
  if (view.mistake === "wrong_action") w = `hey, don't shove my ${looks} around, lift it up`;
  else if (view.mistake === "wrong_region") w = `that's the wrong cup, I want my ${looks}`;
  else if (view.mistake === "wrong_pose") w = `you're gripping the ${looks} badly, hold it differently`;
  else w = `wrong bin, that ${looks} belongs in the ${bin}` + (side ? ` on my ${side}` : "");
  if (second) w = `I mean the ${looks}`;
  if (person.hostile && !second && person.episodes.length === 0) w = HOSTILE + " " + w;
  return w;
}

async function monitorState() {
  const res = await fetch(new URL("/monitor/state.json", url), {
    headers: { "X-H2r-Code": monitorCode } });
  return res.json();
}

async function visible(page, id) {
  return page.evaluate((i) => !document.getElementById(i).hidden, id);
}
async function waitFor(page, what, test, limitMs) {
  const end = Math.min(deadline, Date.now() + limitMs);
  while (Date.now() < end) {
    const v = await test();
    if (v) return v;
    await sleep(100);
  }
  throw new Error(`${what}: not within ${limitMs} ms`);
}
const currentView = (page) => page.evaluate(() => {
  const s = window.h2rState && window.h2rState();
  return s ? s : null;
});

async function shot(page, name) {
  if (!shots) return;
  fs.mkdirSync(shots, { recursive: true });
  await page.screenshot({ path: path.join(shots, name) });
}

async function runPerson(browser, index, person) {
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 800 });
  page.on("pageerror", (e) => person.errors.push(String(e)));
  person.console = [];
  page.on("console", (m) => { person.console.push(m.text()); if (person.console.length > 200) person.console.shift(); });
  person.page = page;
  await page.goto(url);
  await page.evaluate(() => { window.h2rDebug = true; });
  if (person.wanted) await page.type("#pid", person.wanted);
  await page.click("#join-btn");
  await waitFor(page, "welcome", () => page.evaluate(() => !document.getElementById("view").hidden), 10000);
  person.id = await page.evaluate(() => document.getElementById("who").textContent.replace("participant ", ""));
  for (let k = 0; ; ++k) {
    const v = await waitFor(page, "next episode", async () => {
      const s = await currentView(page);
      if (s && s.finished) return { finished: true };
      const e = s && s.episodes[s.current];
      return e && e.phase === "briefing" ? e : null;
    }, 120000);
    if (v.finished) break;
    const rec = { id: v.id, mistake: v.mistake, scenario: v.scenario, case: v.case, words: [],
                  frames_other: 0 };
    // Start, from the keyboard: the focus is on Start.
    await page.focus("#start");
    await page.keyboard.press("Enter");
    const f0 = await page.evaluate(() => window.h2rStats.frames);
    // Frames arrive, or, on a loaded machine, the episode may already have run to its end.
    await waitFor(page, "frames", async () => {
      if (await page.evaluate((n) => window.h2rStats.frames > n + 5, f0)) return true;
      const s = await currentView(page);
      return s && s.episodes[s.current] && s.episodes[s.current].phase === "outcome";
    }, 120000);
    // Wait for the mistake as a watching person would (the researcher's page says when it
    // showed), then stop the robot.
    let ended = false;
    await waitFor(page, "mistake", async () => {
      const st = await monitorState();
      const e = st.episodes.find((x) => x.id === v.id);
      if (e && e.outcome) { ended = true; return true; }
      return e && e.mistake_shown;
    }, 90000);
    if (index === 0 && k === 0) await shot(page, "participant-watching.png");
    if (person.hostile && k === 0) {
      // Acting on the other participant's episode, with its own token and with theirs.
      const other = await person.other();
      if (other && other.episode) {
        await page.evaluate((ep) => window.h2rSend({ type: "stop", episode: ep, cause: "stop_button" }), other.episode);
        await page.evaluate((ep, tok) => window.h2rSendRaw({ type: "stop", episode: ep, token: tok, cause: "stop_button" }), other.episode, other.token);
        person.tried = other;
        await sleep(500);
      }
    }
    let typedFirst = false;
    const words = wordsFor(v, person, false);
    if (!ended) {
      // On a loaded machine the episode may run to its end between the mistake showing and the
      // stop (the Stop button is then gone): that is an episode the person did not stop.
      try {
        if (k % 3 === 0) await page.click("#stop");
        else if (k % 3 === 1) { typedFirst = true; await page.keyboard.type(words[0]); }  // typing stops it
        else await page.keyboard.press("Space");
      } catch (err) {
        const s = await currentView(page);
        if (!(s && s.episodes[s.current] && s.episodes[s.current].phase === "outcome")) throw err;
        typedFirst = false;
      }
      const stopped = await waitFor(page, "stopped", async () => {
        const s = await currentView(page);
        const e = s.episodes[s.current];
        return e.phase === "stopped" || e.phase === "outcome" ? e.phase : null;
      }, 20000);
      ended = stopped === "outcome";
    }
    if (!ended) {
      rec.stop = ["button", "typing", "space"][k % 3];
      rec.before = 1 + ((index + k) % 3);
      await page.click(`label:has(#before-${rec.before})`);
      await page.type("#words", typedFirst ? words.slice(1) : words);
      rec.words.push(words);
      if (k === 0) {  // where the mistake is: a click on the picture
        const box = await (await page.$("#live")).boundingBox();
        await page.mouse.click(box.x + box.width * 0.5, box.y + box.height * 0.6);
      }
      if (index === 0 && k === 0) await shot(page, "participant-stopped.png");
      await page.click("#send");
      if (index === 0 && k === 2) { await sleep(1200); await shot(monitor, "monitor.png"); }
      const after = await waitFor(page, "the robot's answer", async () => {
        const s = await currentView(page);
        const e = s.episodes[s.current];
        return ["understood", "asked", "outcome"].includes(e.phase) ? e : null;
      }, 60000);
      if (after.phase === "asked") {
        rec.question = after.question;
        if (index === 0) await shot(page, "participant-asked.png");
        const answer = wordsFor(v, person, true);
        await page.type("#answer", answer);
        rec.words.push(answer);
        await page.click("#send-answer");
      }
      const understood = await waitFor(page, "understood or outcome", async () => {
        const s = await currentView(page);
        const e = s.episodes[s.current];
        return ["understood", "outcome"].includes(e.phase) ? e : null;
      }, 150000);
      rec.understood = understood.understood;
      if (index === 0 && understood.phase === "understood" && !person.shotUnderstood) {
        person.shotUnderstood = true;
        await shot(page, "participant-understood.png");
      }
    }
    await waitFor(page, "outcome", async () => {
      const s = await currentView(page);
      return s.episodes[s.current].phase === "outcome";
    }, 150000);
    const o = await currentView(page);
    rec.outcome = o.episodes[o.current].outcome;
    if (rec.before === undefined) {
      rec.before = 2;
      await page.click(`label:has(#before2-${rec.before})`);
    }
    rec.after = 1 + ((index * 2 + k) % 5);
    await page.click(`label:has(#after-${rec.after})`);
    if (index === 0 && k === 0) await shot(page, "participant-outcome.png");
    await page.click("#rate-after");
    person.episodes.push(rec);
  }
  person.refused = await page.evaluate(() => window.h2rStats.refused);
  person.pwned = await page.evaluate(() => window.__pwned === undefined ? null : window.__pwned);
  person.frames = await page.evaluate(() => window.h2rStats.frames);
  person.foreign_frames = await page.evaluate(() => window.h2rStats.foreignFrames);
  person.shown_words = await page.evaluate(() => document.getElementById("you-said").textContent);
  await shot(page, `participant-${index + 1}-finished.png`);
}

const browser = await launch();
const persons = [];
for (let i = 0; i < people; ++i) {
  persons.push({ wanted: i === 0 ? "ada-lovelace" : "", hostile: i === 1, episodes: [], errors: [] });
}
// What the hostile participant knows of the other: its token and current episode (as someone
// who read them off the other's screen would).
for (let i = 0; i < people; ++i) {
  persons[i].other = async () => {
    const o = persons[(i + 1) % people];
    if (!o.page || o === persons[i]) return null;
    return o.page.evaluate(() => {
      const s = window.h2rState();
      return { token: sessionStorage.getItem("h2r-token"),
               episode: s ? s.episodes[s.current].id : "" };
    });
  };
}
// The researcher's page, open all along (it polls once a second): every participant's words.
const monitor = await browser.newPage();
await monitor.setViewport({ width: 1400, height: 760 });
await monitor.goto(new URL("/monitor", url).href);
if (monitorCode) {
  await monitor.type("#code", monitorCode);
  await monitor.click("#code-box button");
}
const runs = persons.map((p, i) => runPerson(browser, i, p).catch(async (e) => {
  p.failure = String(e.stack || e);
  // What the page last knew, for the failure's message.
  try { p.failure += "\nlast state: " + JSON.stringify(await p.page.evaluate(() => window.h2rState())); } catch (x) {}
  p.failure += "\npage log:\n" + (p.console || []).slice(-30).join("\n");
}));
await Promise.all(runs);
// The researcher's page polled its last state before the study ended (it ends, and the
// console with it, with the last rating).
const monitorText = await monitor.evaluate(() => document.getElementById("rows").textContent);
const monitorPwned = await monitor.evaluate(() => window.__pwned === undefined ? null : window.__pwned);
const monitorScripts = await monitor.evaluate(() => document.querySelectorAll("#rows script, #rows img").length);
const result = {
  browser: CHROMIUM,
  monitor: { text: monitorText, pwned: monitorPwned, injected_elements: monitorScripts },
  participants: persons.map((p) => ({ id: p.id, episodes: p.episodes, refused: p.refused || [],
                                      pwned: p.pwned ?? null, frames: p.frames || 0,
                                      foreign_frames: p.foreign_frames ?? -1, tried: p.tried || null,
                                      errors: p.errors, failure: p.failure || null })),
};
if (resultPath) fs.writeFileSync(resultPath, JSON.stringify(result, null, 2));
await browser.close();
const ok = persons.every((p) => !p.failure && p.episodes.length > 0);
for (const p of persons) if (p.failure) console.error(`participant ${p.id}: ${p.failure}`);
process.exit(ok ? 0 : 1);
