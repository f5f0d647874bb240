"""A self-contained HTML viewer of alignments: the takes' skeletons animated in sync, with the tempo curve and the
warping path over the distance matrix.

:func:`alignment_html` (``MotionAlignment.to_html``, ``stylewarp view``) shows one pair, :func:`comparison_html`
(``StyleComparison.to_html``, ``report.html`` of ``stylewarp compare`` and ``demo``) one row per take with the
report's table beside them; :func:`stylewarp.blend.blend_html` (``stylewarp blend --html``) uses the latter to
show a blend beside its inputs. The page needs no network: its script, style and data are inline.

What the page gets from Python: the world positions of every joint (forward kinematics,
:func:`stylewarp.kinematics.joint_positions`) of the reference, the other take and the warped take, as integers
in units of :data:`quantum` (1 mm for skeletons in cm or m: the largest power of ten at most 1/1000 of the
skeleton's height), each take's facing direction (one horizontal axis per take, from its shoulders:
:func:`facing_axis`; Fig. 4, a still image, turns each pose to face the reader instead), the tempo curve, the
time map, the path and the distance matrix as a small PNG. The page projects the positions onto each take's
front view and draws line segments on canvases.

Timeline: the page plays the reference's clock. At reference frame ``k`` the reference and the warped take show
frame ``k``, the other take in its own timing its frame at the same time (``k · dt_ref / dt_other``); the
timeline is as long as the longer of the two durations, and the takes that have ended hold their last pose.

Keys: space plays or pauses, the left and right arrows step one frame (with Shift, ten), Home and End go to the
first and last frame, the up and down arrows change the speed.
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
import re
import struct
import zlib
from collections.abc import Mapping
from typing import Any

import numpy as np

from stylewarp._atomic import write_atomically
from stylewarp._table import ROW_COLUMNS, format_cell
from stylewarp.kinematics import joint_positions
from stylewarp.plots import _lateral_axis

__all__ = ["COLORS", "alignment_html", "comparison_html", "facing_axis", "quantum", "write_html"]

#: Colours of the three skeletons (Okabe-Ito, readable with the common colour-vision deficiencies).
COLORS = {"reference": "#000000", "other": "#0072B2", "warped": "#D55E00"}

#: Largest side of the distance-matrix image (the matrix is averaged down to it).
_MATRIX_SIDE = 200

# cividis (colour-blind safe, perceptually uniform), sampled at 9 points and interpolated linearly.
_CIVIDIS = np.array(
    [
        [0, 34, 78],
        [18, 53, 112],
        [59, 73, 108],
        [87, 92, 109],
        [112, 113, 115],
        [138, 134, 120],
        [166, 157, 117],
        [197, 181, 105],
        [234, 208, 81],
    ],
    dtype=np.float64,
)


def quantum(positions: np.ndarray) -> float:
    """The rounding step of the page's coordinates: the largest power of ten at most 1/1000 of the vertical
    extent of ``positions`` (``(n, J, 3)``, Y up), so 1 mm for a skeleton in cm or in m."""
    height = float(np.ptp(positions[..., 1])) if positions.size else 0.0
    if not math.isfinite(height) or height <= 0:
        return 1e-3
    return float(10.0 ** math.floor(math.log10(height / 1000.0)))


def _png(rgb: np.ndarray) -> bytes:
    """An 8-bit RGB PNG of an ``(h, w, 3)`` uint8 array (stdlib zlib, no filter)."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[row].tobytes() for row in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")


def _block_mean(matrix: np.ndarray, side: int) -> np.ndarray:
    """``matrix`` averaged over blocks so that neither side exceeds ``side`` (nearest block per output cell)."""
    n, m = matrix.shape
    rows = np.minimum((np.arange(min(n, side)) * n) // min(n, side), n - 1)
    cols = np.minimum((np.arange(min(m, side)) * m) // min(m, side), m - 1)
    row_sums = np.add.reduceat(matrix, rows, axis=0)
    sums = np.add.reduceat(row_sums, cols, axis=1)
    counts = np.diff(np.append(rows, n))[:, None] * np.diff(np.append(cols, m))[None, :]
    return np.asarray(sums / counts)


def _distance_block_means(x: np.ndarray, y: np.ndarray, side: int) -> np.ndarray:
    """:func:`_block_mean` of the Euclidean distance matrix of ``x`` (n, r) and ``y`` (m, r), computed one block
    of rows of ``x`` at a time, so that memory stays O(m · n / side) however long the takes are."""
    n = len(x)
    starts = np.minimum((np.arange(min(n, side)) * n) // min(n, side), n - 1)
    stops = np.append(starts[1:], n)
    rows = []
    for start, stop in zip(starts, stops):
        diff = x[start:stop, None, :] - y[None, :, :]
        block = np.sqrt(np.sum(diff * diff, axis=-1))
        rows.append(_block_mean(block.mean(axis=0, keepdims=True), side)[0])
    return np.stack(rows)


def _matrix_png(reference_coords: np.ndarray, other_coords: np.ndarray) -> str:
    """Base64 PNG of the pose-distance matrix (reference frames upwards, other frames to the right), cividis."""
    distances = _distance_block_means(reference_coords, other_coords, _MATRIX_SIDE)
    low, high = float(distances.min()), float(distances.max())
    scaled = (distances - low) / (high - low) if high > low else np.zeros_like(distances)
    x = np.clip(scaled, 0.0, 1.0) * (len(_CIVIDIS) - 1)
    k = np.minimum(np.floor(x).astype(int), len(_CIVIDIS) - 2)
    f = (x - k)[..., None]
    rgb = (_CIVIDIS[k] * (1 - f) + _CIVIDIS[k + 1] * f).round().astype(np.uint8)
    return base64.b64encode(_png(np.ascontiguousarray(rgb[::-1]))).decode("ascii")


def _take(name: str, motion: Any, axis: np.ndarray, step: float) -> dict[str, Any]:
    positions = joint_positions(motion)
    return {
        "name": name,
        "frames": int(positions.shape[0]),
        "frame_time": float(motion.frame_time),
        "axis": [round(float(axis[0]), 6), round(float(axis[1]), 6)],
        "positions": np.rint(positions / step).astype(np.int64).reshape(-1).tolist(),
    }


def facing_axis(motion: Any, groups: Any) -> np.ndarray:
    """The front view's horizontal axis ``(x, z)`` of one take, pointing to the body's left: the mean over
    frames of the horizontal vector from the right to the left shoulder (the first two joints of each arm,
    ``groups`` naming the substructure of every joint: ``"left_hand"``, ``"right_hand"``, ...). Shoulders move
    little with the gesture, so the axis follows the body, not the waving arm. Without both arms, or when they
    coincide, the axis along which the take is widest (:func:`stylewarp.plots._lateral_axis`)."""
    parents = np.asarray(motion.parents)
    groups = np.asarray(groups)
    positions = joint_positions(motion)
    sides = []
    for side in ("left_hand", "right_hand"):
        members = groups == side
        roots = [j for j in np.flatnonzero(members) if parents[j] < 0 or not members[parents[j]]]
        chain = [j for j in np.flatnonzero(members) if j in roots or parents[j] in roots]
        sides.append(positions[:, chain][..., [0, 2]].mean(axis=1) if chain else None)
    if sides[0] is not None and sides[1] is not None:
        lateral = (sides[0] - sides[1]).mean(axis=0)
        norm = float(np.hypot(*lateral))
        if norm > 1e-9 * max(float(np.ptp(positions)), 1e-300):
            return np.asarray(lateral / norm)
    return _lateral_axis(positions, groups)


def _row(name: str, result: Any, step: float) -> dict[str, Any]:
    groups = result.basis.groups_
    axis = facing_axis(result.other, groups)
    tempo = result.tempo_statistics()
    return {
        "name": name,
        "other": _take(name, result.other, axis, step),
        "warped": _take(f"{name} warped", result.warped, axis, step),
        "time_map": [round(float(t), 2) for t in result.time_map],
        "tempo": [float(f"{t:.3g}") for t in result.tempo],
        "path": result.path.astype(int).reshape(-1).tolist(),
        "matrix": _matrix_png(np.asarray(result.reference_coords), np.asarray(result.other_coords)),
        "summary": f"{result.method.name}: duration ratio {result.duration_ratio:.2f}, longest run "
        f"{result.longest_run}, tempo {tempo['min']:.2f}-{tempo['max']:.2f}",
    }


def _data(reference: Any, reference_name: str, groups: Any, rows: Mapping[str, Any]) -> dict[str, Any]:
    step = quantum(joint_positions(reference))
    return {
        "version": 1,
        "quantum": step,
        "parents": [int(p) for p in reference.parents],
        "reference": _take(reference_name, reference, facing_axis(reference, groups), step),
        "rows": [_row(name, result, step) for name, result in rows.items()],
        "colors": COLORS,
    }


def _page(title: str, data: dict[str, Any], table: str = "") -> str:
    # no "<" inside the script element at all (no "</script>", no "<!--"): JSON's \u003c instead
    payload = json.dumps(data, separators=(",", ":")).replace("<", "\\u003c")
    side = f'<aside aria-label="Report table">{table}</aside>' if table else ""
    parts = {"TITLE": html.escape(title), "TABLE": side, "DATA": payload, "SCRIPT": _SCRIPT}
    return re.sub(r"@(TITLE|TABLE|DATA|SCRIPT)@", lambda m: parts[m.group(1)], _TEMPLATE)  # one pass


def alignment_html(result: Any, title: str | None = None, names: tuple[str, str] | None = None) -> str:
    """The viewer page of one :class:`stylewarp.MotionAlignment` as a string (see the module docs).

    Args:
        result: the alignment.
        title: the page's title (default: "stylewarp: <other> on <reference>").
        names: the names of the reference and the other take (default "reference", "other").
    """
    ref_name, other_name = names or ("reference", "other")
    title = title or f"stylewarp: {other_name} aligned to {ref_name}"
    return _page(title, _data(result.reference, ref_name, result.basis.groups_, {other_name: result}))


def comparison_html(comparison: Any, title: str | None = None) -> str:
    """The viewer page of a :class:`stylewarp.StyleComparison`: one row per take (the reference, the take and
    the take warped, tempo and path), all in sync, with the report's timing table beside them."""

    rows = comparison.rows()
    head = '<th scope="col">take</th>' + "".join(f'<th scope="col">{html.escape(str(r["take"]))}</th>' for r in rows)
    body = "".join(
        f'<tr><th scope="row">{html.escape(title)}</th>'
        + "".join(f"<td>{html.escape(format_cell(key, row[key]))}</td>" for row in rows)
        + "</tr>"
        for title, key in ROW_COLUMNS
        if key != "take"
    )
    table = (
        f"<table><caption>Timing against {html.escape(comparison.reference_name)}</caption>"
        f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    )
    title = title or f"stylewarp: styles compared with {comparison.reference_name}"
    data = _data(comparison.reference, comparison.reference_name, comparison.basis.groups_, comparison.alignments)
    return _page(title, data, table)


def write_html(path: str | os.PathLike[str], page: str) -> None:
    """Writes a page atomically (UTF-8)."""
    write_atomically(path, [page.encode("utf-8")])


_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>@TITLE@</title>
<style>
body { font: 14px/1.4 system-ui, sans-serif; margin: 12px; color: #111; background: #fff; }
h1 { font-size: 18px; margin: 0 0 8px; }
#controls { display: flex; flex-wrap: wrap; gap: 8px; align-items: center; margin-bottom: 8px; }
#controls button { font: inherit; padding: 2px 10px; }
#controls button[aria-pressed="true"] { background: #333; color: #fff; }
#scrub { width: 320px; }
#layout { display: flex; flex-wrap: wrap; gap: 16px; align-items: flex-start; }
.row { border-top: 1px solid #ccc; padding: 6px 0; }
.row h2 { font-size: 15px; margin: 0 0 4px; }
.skeletons, .plots { display: flex; flex-wrap: wrap; gap: 8px; align-items: flex-end; }
figure { margin: 0; display: table; }
figcaption { font-size: 13px; display: table-caption; caption-side: top; }
canvas { border: 1px solid #ddd; display: block; }
aside table { border-collapse: collapse; font-size: 13px; }
aside th, aside td { border: 1px solid #bbb; padding: 2px 6px; text-align: right; }
aside th[scope="row"] { text-align: left; font-weight: normal; }
aside caption { font-weight: bold; text-align: left; }
.swatch { display: inline-block; width: 18px; height: 4px; vertical-align: middle; margin-right: 4px; }
.hint { color: #444; font-size: 12px; }
</style>
</head>
<body>
<h1>@TITLE@</h1>
<div id="controls" role="group" aria-label="Playback">
<button id="play" type="button" aria-label="Play or pause (space)">Pause</button>
<label for="scrub">Frame</label>
<input id="scrub" type="range" min="0" max="0" value="0" step="1">
<span id="frame" aria-live="off">frame 0</span>
<span role="group" aria-label="Speed" id="speeds"></span>
<span class="hint">Keys: space play/pause, &larr;/&rarr; one frame (Shift: ten), Home/End first/last,
&uarr;/&darr; speed</span>
</div>
<div id="layout"><main id="rows"></main>@TABLE@</div>
<script type="application/json" id="stylewarp-data">@DATA@</script>
<script>@SCRIPT@</script>
</body>
</html>
"""

_SCRIPT = r"""
"use strict";
(function () {
  const D = JSON.parse(document.getElementById("stylewarp-data").textContent);
  const Q = D.quantum, P = D.parents, J = P.length, C = D.colors;
  // a root with a single child is a placeholder carrying the translation (often on the floor): no bone to it
  const children = P.map(function (_, j) { return P.filter(function (q) { return q === j; }).length; });
  const drawn = P.map(function (q) { return q >= 0 && !(P[q] < 0 && children[q] === 1); });
  const ref = D.reference, dt = ref.frame_time;
  const SPEEDS = [0.25, 0.5, 1, 2];
  const W = 200, H = 260;
  // timeline in reference frames: as long as the longer of the reference and each other take
  let T = ref.frames;
  for (const r of D.rows) {
    T = Math.max(T, Math.floor((r.other.frames - 1) * r.other.frame_time / dt + 1e-9) + 1);
  }
  // front-view 2-D coordinates of every take: u along its facing axis, v up
  function project(take) {
    const n = take.frames, a = take.axis, p = take.positions, uv = new Float32Array(n * J * 2);
    let mean = 0;
    for (let f = 0; f < n; f++) {
      for (let j = 0; j < J; j++) {
        const k = (f * J + j) * 3;
        uv[(f * J + j) * 2] = (p[k] * a[0] + p[k + 2] * a[1]) * Q;
        uv[(f * J + j) * 2 + 1] = p[k + 1] * Q;
      }
      mean += uv[f * J * 2];
    }
    mean /= n;
    for (let f = 0; f < n; f++) for (let j = 0; j < J; j++) uv[(f * J + j) * 2] -= mean;
    take.uv = uv;
    return take;
  }
  const takes = [project(ref)];
  for (const r of D.rows) { takes.push(project(r.other)); takes.push(project(r.warped)); }
  let umax = 1e-9, vmin = Infinity, vmax = -Infinity;
  for (const t of takes) {
    for (let i = 0; i < t.uv.length; i += 2) {
      umax = Math.max(umax, Math.abs(t.uv[i]));
      vmin = Math.min(vmin, t.uv[i + 1]); vmax = Math.max(vmax, t.uv[i + 1]);
    }
  }
  const scale = 0.9 * Math.min(W / (2 * umax), H / Math.max(vmax - vmin, 1e-9));
  const panels = [], plots = [];
  function el(tag, attrs, text) {
    const e = document.createElement(tag);
    for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
    if (text) e.textContent = text;
    return e;
  }
  function figure(parent, caption, color, w, h, label) {
    const fig = el("figure"), cap = el("figcaption");
    if (color) { const s = el("span", {"class": "swatch"}); s.style.background = color; cap.appendChild(s); }
    cap.appendChild(document.createTextNode(caption));
    const c = el("canvas", {width: w, height: h, role: "img", "aria-label": label});
    fig.appendChild(cap); fig.appendChild(c); parent.appendChild(fig);
    return c;
  }
  const rowsEl = document.getElementById("rows");
  D.rows.forEach(function (r, ri) {
    const sec = el("section", {"class": "row", "aria-label": "Take " + r.name});
    sec.appendChild(el("h2", {}, r.name + " on " + ref.name + " (" + r.summary + ")"));
    const sk = el("div", {"class": "skeletons"});
    sec.appendChild(sk);
    const views = [["reference", ref.name + " (reference)", ref, "ref"],
                   ["other", r.name + " in its own timing", r.other, "own"],
                   ["warped", r.name + " warped onto the reference", r.warped, "ref"]];
    for (const [kind, caption, take, clock] of views) {
      const c = figure(sk, caption, C[kind], W, H, "Skeleton: " + caption);
      c.dataset.kind = kind; c.dataset.row = ri;
      panels.push({canvas: c, take: take, clock: clock, color: C[kind]});
    }
    const pl = el("div", {"class": "plots"});
    sec.appendChild(pl);
    const tc = figure(pl, "tempo of " + r.name + " (take s per reference s)", null, 420, 150,
                      "Tempo curve of " + r.name + " over the reference time, with the playback cursor");
    const mc = figure(pl, "path over the distance matrix (reference \u2191, take \u2192, dark = alike)", null,
                      170, 150,
                      "Warping path over the pose-distance matrix, reference frames upwards, " + r.name +
                      " frames to the right, with the playback cursor");
    const img = new Image();
    const plot = {tempo: tc, matrix: mc, row: r, img: img, ready: false};
    img.onload = function () { plot.ready = true; draw(); };
    img.src = "data:image/png;base64," + r.matrix;
    plots.push(plot);
    rowsEl.appendChild(sec);
  });

  function drawSkeleton(p, k) {
    const t = p.take, g = p.canvas.getContext("2d");
    let f = p.clock === "ref" ? k : Math.round(k * dt / t.frame_time);
    f = Math.max(0, Math.min(t.frames - 1, f));
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, W, H);
    const x0 = W / 2, y0 = H - 0.05 * H - (-vmin) * scale;
    g.strokeStyle = "#999999"; g.lineWidth = 1;
    g.beginPath(); g.moveTo(4, H - 0.05 * H + 0.5); g.lineTo(W - 4, H - 0.05 * H + 0.5); g.stroke();
    g.strokeStyle = p.color; g.lineWidth = 3; g.lineCap = "round";
    g.beginPath();
    const uv = t.uv, b = f * J * 2;
    for (let j = 0; j < J; j++) {
      const q = P[j];
      if (!drawn[j]) continue;
      g.moveTo(x0 + uv[b + 2 * q] * scale, y0 - uv[b + 2 * q + 1] * scale);
      g.lineTo(x0 + uv[b + 2 * j] * scale, y0 - uv[b + 2 * j + 1] * scale);
    }
    g.stroke();
  }
  function drawPlots(p, k) {
    const r = p.row, n = ref.frames, i = Math.min(k, n - 1);
    // tempo
    let g = p.tempo.getContext("2d");
    const tw = p.tempo.width, th = p.tempo.height, L = 34, B = 18;
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, tw, th);
    let hi = 1;
    for (const v of r.tempo) hi = Math.max(hi, v);
    hi *= 1.1;
    const X = function (f) { return L + (tw - L - 6) * f / Math.max(n - 1, 1); };
    const Y = function (v) { return th - B - (th - B - 6) * v / hi; };
    g.strokeStyle = "#bbbbbb"; g.lineWidth = 1; g.setLineDash([4, 3]);
    g.beginPath(); g.moveTo(L, Y(1)); g.lineTo(tw - 6, Y(1)); g.stroke(); g.setLineDash([]);
    g.strokeStyle = "#555555";
    g.beginPath(); g.moveTo(L, 6); g.lineTo(L, th - B); g.lineTo(tw - 6, th - B); g.stroke();
    g.fillStyle = "#333333"; g.font = "11px sans-serif";
    g.fillText("1", L - 12, Y(1) + 4); g.fillText(hi.toFixed(1), 2, 14);
    g.fillText("0 s", L, th - 4); g.fillText(((n - 1) * dt).toFixed(2) + " s", tw - 48, th - 4);
    g.strokeStyle = C.warped; g.lineWidth = 2;
    g.beginPath();
    r.tempo.forEach(function (v, f) { if (f) g.lineTo(X(f), Y(v)); else g.moveTo(X(f), Y(v)); });
    g.stroke();
    g.strokeStyle = "#000000"; g.lineWidth = 1.5;
    g.beginPath(); g.moveTo(X(i), 6); g.lineTo(X(i), th - B); g.stroke();
    // path over the matrix
    g = p.matrix.getContext("2d");
    const mw = p.matrix.width, mh = p.matrix.height, m = r.other.frames;
    g.fillStyle = "#ffffff"; g.fillRect(0, 0, mw, mh);
    if (p.ready) { g.imageSmoothingEnabled = false; g.drawImage(p.img, 0, 0, mw, mh); }
    const MX = function (j) { return (j + 0.5) * mw / m; }, MY = function (f) { return mh - (f + 0.5) * mh / n; };
    for (const [w, col] of [[3, "#000000"], [1.5, "#ffffff"]]) {
      g.strokeStyle = col; g.lineWidth = w;
      g.beginPath();
      for (let s = 0; s < r.path.length; s += 2) {
        if (s) g.lineTo(MX(r.path[s + 1]), MY(r.path[s])); else g.moveTo(MX(r.path[s + 1]), MY(r.path[s]));
      }
      g.stroke();
    }
    g.fillStyle = "#CC79A7"; g.strokeStyle = "#000000"; g.lineWidth = 1.5;
    g.beginPath(); g.arc(MX(r.time_map[i]), MY(i), 5, 0, 2 * Math.PI); g.fill(); g.stroke();
  }

  const playBtn = document.getElementById("play"), scrub = document.getElementById("scrub");
  const label = document.getElementById("frame"), speedsEl = document.getElementById("speeds");
  scrub.max = String(T - 1);
  let frame = 0, playing = true, speed = 1, clock = 0, last = null;
  const speedBtns = SPEEDS.map(function (s) {
    const b = el("button", {type: "button", "aria-pressed": String(s === speed), "aria-label": "Speed " + s + "x"},
                 s + "\u00d7");
    b.addEventListener("click", function () { setSpeed(s); });
    speedsEl.appendChild(b);
    return b;
  });
  function setSpeed(s) {
    speed = s;
    speedBtns.forEach(function (b, k) { b.setAttribute("aria-pressed", String(SPEEDS[k] === s)); });
  }
  function draw() {
    for (const p of panels) drawSkeleton(p, frame);
    for (const p of plots) drawPlots(p, frame);
    scrub.value = String(frame);
    const rf = Math.min(frame, ref.frames - 1);
    label.textContent = "frame " + frame + " / " + (T - 1) + " (" + (frame * dt).toFixed(2) + " s; reference " +
      rf + ")";
    scrub.setAttribute("aria-valuetext", label.textContent);
  }
  function seek(k) {
    frame = ((k % T) + T) % T; clock = frame * dt; draw();
  }
  function setPlaying(on) {
    playing = on; last = null; playBtn.textContent = on ? "Pause" : "Play";
    playBtn.setAttribute("aria-pressed", String(on));
  }
  playBtn.addEventListener("click", function () { setPlaying(!playing); });
  scrub.addEventListener("input", function () { setPlaying(false); seek(Number(scrub.value)); });
  window.addEventListener("keydown", function (e) {
    let handled = true;
    if (e.key === " " || e.key === "k") setPlaying(!playing);
    else if (e.key === "ArrowRight") { setPlaying(false); seek(frame + (e.shiftKey ? 10 : 1)); }
    else if (e.key === "ArrowLeft") { setPlaying(false); seek(frame - (e.shiftKey ? 10 : 1)); }
    else if (e.key === "Home") { setPlaying(false); seek(0); }
    else if (e.key === "End") { setPlaying(false); seek(T - 1); }
    else if (e.key === "ArrowUp") setSpeed(SPEEDS[Math.min(SPEEDS.indexOf(speed) + 1, SPEEDS.length - 1)]);
    else if (e.key === "ArrowDown") setSpeed(SPEEDS[Math.max(SPEEDS.indexOf(speed) - 1, 0)]);
    else handled = false;
    if (handled) e.preventDefault();
  }, true);
  function tick(now) {
    if (playing) {
      if (last !== null) {
        clock = (clock + speed * (now - last) / 1000) % (T * dt);
        const k = Math.floor(clock / dt);
        if (k !== frame) { frame = k; draw(); }
      }
      last = now;
    }
    requestAnimationFrame(tick);
  }
  window.stylewarpViewer = {
    get frame() { return frame; }, get frames() { return T; }, get playing() { return playing; },
    get speed() { return speed; }
  };
  setPlaying(true);
  draw();
  requestAnimationFrame(tick);
})();
"""
