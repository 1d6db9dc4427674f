"""report: one self-contained HTML page per session, for the coach and the sports scientist.

Reads what the earlier stages recorded (``stage.json``: their summaries, parameters and outputs)
and lays it out: the headline numbers first (speed, stroke rate and length, velocity variation,
running stride metrics, SWUM's predicted speed and efficiency), then each stage's plots (embedded,
so the page can be mailed or opened offline) and links to its tables and exports. Stages that did
not run are listed as such, with the command that runs them.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from .. import __version__

NAME = "report"
REQUIRES: list[str] = []

# headline: (stage, key in its recorded summary, label, unit, format)
HEADLINE = [
    ("kinematics", "mean_speed_mps", "mean speed", "m/s", "{:.2f}"),
    ("kinematics", "stroke_rate_cpm", "stroke rate", "cycles/min", "{:.1f}"),
    ("kinematics", "stroke_rate_from_period_cpm", "stroke rate from the whole trial's period", "cycles/min", "{:.1f}"),
    ("kinematics", "stroke_length_m", "stroke length", "m", "{:.2f}"),
    ("kinematics", "velocity_cv_pct", "intra-cycle velocity variation", "%", "{:.1f}"),
    ("kinematics", "index_of_coordination_pct", "index of coordination", "%", "{:.1f}"),
    ("kinematics", "kicks_per_cycle", "kicks per cycle", "", "{:.1f}"),
    ("kinematics", "stride_frequency_hz", "stride frequency", "Hz", "{:.2f}"),
    ("kinematics", "stride_length_m", "stride length", "m", "{:.2f}"),
    ("kinematics", "contact_time_s", "contact time", "s", "{:.3f}"),
    ("kinematics", "flight_time_s", "flight time", "s", "{:.3f}"),
    ("swum", ("free", "speed_mps"), "SWUM predicted speed", "m/s", "{:.2f}"),
    ("swum", ("free", "efficiency"), "SWUM propulsive efficiency", "", "{:.3f}"),
    ("swum", ("measured", "residual_rms_n"), "SWUM residual at the measured speed", "N", "{:.0f}"),
]

STYLE = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222}
h1{font-size:1.5em} h2{font-size:1.15em;border-bottom:1px solid #ccc;padding-bottom:.2em}
.head{display:flex;flex-wrap:wrap;gap:.6em} .num{background:#f3f6fa;border-radius:6px;padding:.6em .9em}
.num b{display:block;font-size:1.4em} .num span{font-size:.8em;color:#555}
img{max-width:100%;border:1px solid #ddd;margin:.3em 0} table{border-collapse:collapse}
td,th{padding:.15em .6em;border-bottom:1px solid #eee;text-align:left;font-size:.9em}
.missing{color:#888} .failed{color:#a00;font-weight:600} code{background:#f4f4f4;padding:0 .3em}
"""


def _get(summary: dict, key):
    if isinstance(key, tuple):
        for k in key:
            summary = summary.get(k, {}) if isinstance(summary, dict) else {}
        return summary if not isinstance(summary, dict) else None
    return summary.get(key)


def _records(root: Path) -> dict[str, dict]:
    out = {}
    for d in sorted(root.iterdir()) if root.is_dir() else []:
        f = d / "stage.json"
        if f.is_file() and d.name != NAME:
            try:
                out[d.name] = json.loads(f.read_text())
            except ValueError:
                out[d.name] = {"error": f"unreadable {f.name}"}
    return out


def _summary_of(rec: dict) -> dict:
    s = dict(rec.get("summary") or {})
    for k in ("free", "measured"):
        if k in rec:
            s[k] = rec[k]
    return s


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img alt="{html.escape(path.name)}" src="data:image/png;base64,{data}">'


def render(session: Path, analysis_root: Path, pipeline: list[str]) -> str:
    recs = _records(analysis_root)
    meta = {}
    mf = session / "manifest.json"
    if mf.is_file():
        try:
            meta = json.loads(mf.read_text())
        except ValueError:
            meta = {}
    parts = [f"<!doctype html><meta charset=utf-8><title>{html.escape(session.name)} — poolcap</title>",
             f"<style>{STYLE}</style>", f"<h1>Session {html.escape(session.name)}</h1>"]
    facts = [(k, meta[k]) for k in ("athlete", "started_utc", "duration_s", "frames", "state") if k in meta]
    if facts:
        parts.append("<p>" + " · ".join(f"{html.escape(str(k))}: <b>{html.escape(str(v))}</b>" for k, v in facts) + "</p>")
    cards = []
    for stage, key, label, unit, fmt in HEADLINE:
        if stage in recs and not recs[stage].get("error") and not recs[stage].get("skipped"):
            v = _get(_summary_of(recs[stage]), key)
            if isinstance(v, (int, float)):
                cards.append(f'<div class=num><b>{fmt.format(v)} {html.escape(unit)}</b><span>{html.escape(label)}</span></div>')
    if cards:
        parts.append("<div class=head>" + "".join(cards) + "</div>")
    for stage in pipeline:
        if stage == NAME:
            continue
        rec = recs.get(stage)
        parts.append(f"<h2>{html.escape(stage)}</h2>")
        if rec is None:
            parts.append(f'<p class=missing>not run — <code>poolcap analyze {html.escape(str(session))} '
                         f'--stages {html.escape(stage)}</code></p>')
            continue
        if rec.get("error"):
            parts.append(f"<p class=failed>did not succeed: {html.escape(str(rec['error']))}</p>")
        if rec.get("skipped"):
            parts.append(f"<p class=missing>skipped: {html.escape(str(rec['skipped']))}</p>")
        summ = {k: v for k, v in _summary_of(rec).items() if not isinstance(v, (dict, list))}
        if summ:
            rows = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_fmt(v))}</td></tr>" for k, v in summ.items())
            parts.append(f"<table>{rows}</table>")
        outs = [analysis_root / stage / o for o in rec.get("outputs", [])]
        for p in outs:
            if p.suffix == ".png" and p.is_file():
                parts.append(_img(p))
        links = [p for p in outs if p.suffix != ".png" and p.is_file()]
        if links:
            parts.append("<p>files: " + ", ".join(
                f'<a href="../{html.escape(stage)}/{html.escape(str(p.relative_to(analysis_root / stage)))}">'
                f"{html.escape(str(p.relative_to(analysis_root / stage)))}</a>" for p in links) + "</p>")
        parts.append(f"<p class=missing>{html.escape(rec.get('software', ''))}, "
                     f"{html.escape(str(rec.get('finished_utc', '')))}, CPU {rec.get('cpu_s', '?')} s</p>")
    parts.append(f"<p class=missing>made by poolcap {__version__}</p>")
    return "\n".join(parts)


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def run(ctx) -> None:
    from ..analyze import PIPELINE

    page = render(ctx.session, ctx.analysis_root, [n for n, _ in PIPELINE])
    out = ctx.out / "report.html"
    out.write_text(page)
    ctx.record(outputs=[out])
