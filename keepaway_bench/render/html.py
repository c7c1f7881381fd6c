"""A self-contained HTML replay player: one file, inline CSS and JS, the frames as inline JSON, a <canvas>.

Controls: play/pause (space), step back/forward (left/right arrows), first/last frame (Home/End), a
slider over the frames, and a speed (1x = ``fps`` frames per second; 10 is real time, one cycle 100 ms).
It plays on opening; ``<file>.html#frame=K`` opens it paused at frame K (1-based).
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from ..task import CYCLES_PER_SECOND
from . import scene
from .replay import REASONS, Replay


def replay_data(replay: Replay, fps: float = 10.0) -> dict:
    """The JSON the player reads: task, view, frames (positions rounded to 1 cm, body angles to 1 degree)."""
    hx, hy = scene.view(replay)
    ep = replay.episode
    players = [[v for p in frame for v in (round(float(p[0]), 2), round(float(p[1]), 2), int(round(float(p[4]))))]
               for frame in replay.players]
    return {
        "title": replay.title(),
        "task": replay.task.name,
        "source": replay.source,
        "region": [replay.task.length, replay.task.width],
        "view": [round(hx, 3), round(hy, 3)],
        "keepers": replay.task.keepers,
        "takers": replay.task.takers,
        "fps": fps,
        "episode": {"number": ep.number, "start": ep.start, "end": ep.end, "duration": ep.duration,
                    "reason": ep.reason, "reason_text": REASONS.get(ep.reason, ep.reason)},
        "cycles": [int(c) for c in replay.cycles],
        "players": players,  # per frame: x, y, body of keepers 1..n then takers 1..m
        "ball": [[round(float(b[0]), 2), round(float(b[1]), 2)] for b in replay.ball],
        "decisions": [[d.cycle - ep.start, d.keeper, d.action, d.receiver, d.text()] for d in replay.decisions],
        "recent": scene.RECENT,
        "cycles_per_second": CYCLES_PER_SECOND,
        "colors": {k: "rgb(%d,%d,%d)" % v for k, v in scene.COLOURS.items()},
    }


_CSS = """
body { background: #181818; color: #e8e8e8; font: 14px/1.35 system-ui, sans-serif; margin: 12px; }
h1 { font-size: 15px; font-weight: 600; margin: 0 0 6px 0; }
#info { margin: 4px 0; white-space: pre; font-family: ui-monospace, monospace; font-size: 13px; }
#dec { color: #969696; } #dec.now { color: rgb(255,210,0); }
canvas { display: block; border: 1px solid #333; }
#controls { display: flex; gap: 6px; align-items: center; margin-top: 6px; }
button { background: #333; color: #eee; border: 1px solid #555; border-radius: 3px; padding: 2px 8px; cursor: pointer; }
#slider { flex: 1; max-width: 420px; }
"""

_JS = r"""
(function () {
  "use strict";
  const R = JSON.parse(document.getElementById("replay-data").textContent);
  const C = R.colors, N = R.cycles.length, n = R.keepers, P = R.keepers + R.takers;
  const canvas = document.getElementById("field"), ctx = canvas.getContext("2d");
  const slider = document.getElementById("slider"), playBtn = document.getElementById("play");
  const speedSel = document.getElementById("speed");
  const timeEl = document.getElementById("time"), decEl = document.getElementById("dec");
  const byFrame = {};
  for (const d of R.decisions) (byFrame[d[0]] = byFrame[d[0]] || []).push(d);
  const last = new Array(N); let cur = -1;
  for (let i = 0; i < N; i++) { if (byFrame[i]) cur = i; last[i] = cur; }
  const maxW = 600, maxH = 520, hx = R.view[0], hy = R.view[1];
  const scale = Math.min((maxW - 20) / (2 * hx), (maxH - 20) / (2 * hy));
  const W = Math.round(2 * hx * scale) + 20, H = Math.round(2 * hy * scale) + 20;
  const dpr = window.devicePixelRatio || 1;
  canvas.width = W * dpr; canvas.height = H * dpr; canvas.style.width = W + "px"; canvas.style.height = H + "px";
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  const pr = Math.max(7, Math.min(12, 0.45 * scale)), br = Math.max(3, pr * 0.42);
  slider.max = N - 1;
  const X = (x) => W / 2 + x * scale, Y = (y) => H / 2 + y * scale;
  let frame = 0, playing = false, acc = 0, lastT = null;

  function disc(x, y, r, fill, stroke) {
    ctx.beginPath(); ctx.arc(x, y, r, 0, 2 * Math.PI); ctx.fillStyle = fill; ctx.fill();
    if (stroke) { ctx.lineWidth = 1; ctx.strokeStyle = stroke; ctx.stroke(); }
  }
  function draw(i) {
    frame = i; slider.value = i;
    ctx.fillStyle = C.background; ctx.fillRect(0, 0, W, H);
    const L = R.region[0], Wd = R.region[1];
    ctx.fillStyle = C.field; ctx.fillRect(X(-L / 2), Y(-Wd / 2), L * scale, Wd * scale);
    ctx.lineWidth = 2; ctx.strokeStyle = C.line; ctx.strokeRect(X(-L / 2), Y(-Wd / 2), L * scale, Wd * scale);
    const pl = R.players[i], j = last[i], recent = (j >= 0 && i - j < R.recent) ? byFrame[j] : [];
    const px = (p) => X(pl[3 * p]), py = (p) => Y(pl[3 * p + 1]);
    for (const d of recent) if (d[3] >= 0) {
      ctx.beginPath(); ctx.moveTo(px(d[1]), py(d[1])); ctx.lineTo(px(d[3]), py(d[3]));
      ctx.lineWidth = 2; ctx.setLineDash([6, 4]); ctx.strokeStyle = C.highlight; ctx.stroke(); ctx.setLineDash([]);
    }
    ctx.font = "bold " + Math.round(pr * 1.1) + "px sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
    for (let p = 0; p < P; p++) {
      const x = px(p), y = py(p), keeper = p < n;
      if (keeper && recent.some((d) => d[1] === p)) disc(x, y, pr + (j === i ? 5 : 3), C.highlight);
      disc(x, y, pr, keeper ? C.keeper : C.taker, C.outline);
      const a = pl[3 * p + 2] * Math.PI / 180;
      ctx.beginPath(); ctx.moveTo(x + 0.4 * pr * Math.cos(a), y + 0.4 * pr * Math.sin(a));
      ctx.lineTo(x + 1.6 * pr * Math.cos(a), y + 1.6 * pr * Math.sin(a));
      ctx.lineWidth = 2; ctx.strokeStyle = C.outline; ctx.stroke();
      ctx.fillStyle = C.text; ctx.fillText(String(keeper ? p + 1 : p - n + 1), x, y + 1);
    }
    const b = R.ball[i];
    disc(X(b[0]), Y(b[1]), br, C.ball, C.outline);
    const c = R.cycles[i], ep = R.episode;
    timeEl.textContent = "cycle " + c + "   t = " + ((c - ep.start) / R.cycles_per_second).toFixed(1) + " s of " +
      (ep.duration / R.cycles_per_second).toFixed(1) + " s   frame " + (i + 1) + "/" + N;
    let text, now = false;
    if (j < 0) text = "no decision yet";
    else {
      const t = byFrame[j].map((d) => "#" + (d[1] + 1) + " " + d[4]).join(", ");
      now = j === i;
      text = now ? "decides: " + t : "last decision (" + ((i - j) / R.cycles_per_second).toFixed(1) + " s ago): " + t;
    }
    if (i === N - 1) text += "; ends at cycle " + ep.end + ": " + ep.reason_text;
    decEl.textContent = text; decEl.className = now ? "now" : "";
  }
  function setPlaying(on) {
    playing = on; playBtn.textContent = on ? "|| pause" : "\u25B6 play"; lastT = null; acc = 0;
    if (on) requestAnimationFrame(tick);
  }
  function tick(ts) {
    if (!playing) return;
    if (lastT !== null) acc += (ts - lastT) / 1000 * R.fps * parseFloat(speedSel.value);
    lastT = ts;
    if (acc >= 1) {
      const k = Math.floor(acc); acc -= k;
      if (frame + k >= N - 1) { draw(N - 1); setPlaying(false); return; }
      draw(frame + k);
    }
    requestAnimationFrame(tick);
  }
  playBtn.onclick = () => { if (!playing && frame >= N - 1) draw(0); setPlaying(!playing); };
  document.getElementById("back").onclick = () => { setPlaying(false); draw(Math.max(0, frame - 1)); };
  document.getElementById("fwd").onclick = () => { setPlaying(false); draw(Math.min(N - 1, frame + 1)); };
  document.getElementById("first").onclick = () => { setPlaying(false); draw(0); };
  slider.oninput = () => { setPlaying(false); draw(parseInt(slider.value, 10)); };
  document.addEventListener("keydown", (e) => {
    if (e.target === speedSel) return;
    if (e.key === " ") { e.preventDefault(); playBtn.onclick(); }
    else if (e.key === "ArrowLeft") { e.preventDefault(); document.getElementById("back").onclick(); }
    else if (e.key === "ArrowRight") { e.preventDefault(); document.getElementById("fwd").onclick(); }
    else if (e.key === "Home") { setPlaying(false); draw(0); }
    else if (e.key === "End") { setPlaying(false); draw(N - 1); }
  });
  const m = /^#frame=(\d+)$/.exec(window.location.hash);  // #frame=K: open paused at frame K (1-based)
  if (m) draw(Math.min(N, Math.max(1, parseInt(m[1], 10))) - 1);
  else { draw(0); setPlaying(true); }
})();
"""


def page(replay: Replay, fps: float = 10.0) -> str:
    """The HTML document."""
    data = json.dumps(replay_data(replay, fps), separators=(",", ":"), allow_nan=False)
    data = data.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")  # safe inside <script>
    title = html.escape(replay.title())
    ep = replay.episode
    k, m = replay.task.keepers, replay.task.takers
    legend = (f'<span style="color:rgb{scene.KEEPER}">&#9679;</span> keepers 1..{k} &nbsp; '
              f'<span style="color:rgb{scene.TAKER}">&#9679;</span> takers 1..{m} &nbsp; '
              f'<span style="color:rgb{scene.HIGHLIGHT}">&#9679;</span> deciding keeper')
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>{_CSS}</style>
</head>
<body>
<h1>{title}</h1>
<div>cycles {ep.start}..{ep.end} ({ep.duration / CYCLES_PER_SECOND:.1f} s), {html.escape(REASONS.get(ep.reason, ep.reason))}
&nbsp;|&nbsp; {legend}</div>
<div id="info"><span id="time"></span>
<span id="dec"></span></div>
<canvas id="field" width="600" height="520"></canvas>
<div id="controls">
<button id="first" title="first frame (Home)">|&#x25C0;</button>
<button id="back" title="step back (&larr;)">&#x25C0;</button>
<button id="play" title="play / pause (space)">&#x25B6; play</button>
<button id="fwd" title="step forward (&rarr;)">&#x25B6;|</button>
<input id="slider" type="range" min="0" max="0" value="0" step="1">
<label>speed <select id="speed">
<option value="0.25">0.25x</option><option value="0.5">0.5x</option><option value="1" selected>1x</option>
<option value="2">2x</option><option value="4">4x</option><option value="8">8x</option></select></label>
</div>
<script type="application/json" id="replay-data">{data}</script>
<script>{_JS}</script>
</body>
</html>
"""


def write_html(replay: Replay, path: Path, fps: float = 10.0) -> int:
    """Write the player to ``path``; returns its size in bytes."""
    text = page(replay, fps)
    Path(path).write_text(text, encoding="utf-8")
    return Path(path).stat().st_size
