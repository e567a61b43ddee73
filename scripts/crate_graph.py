"""Draw the workspace's crate graph as an SVG (docs/crates.svg) from the manifests.

    python3 scripts/crate_graph.py            # writes docs/crates.svg
    python3 scripts/crate_graph.py --check    # exits 1 if docs/crates.svg is not what it would write

The edges are the normal (not dev-only) dependencies between the workspace's crates as
`cargo metadata --no-deps` reports them, without the ones a longer path already implies (so
`sins-cli → sins-core` is drawn through `sins-lab`). No graphviz: the layout is layered by the
longest dependency path, which for this workspace is small enough to place by hand-ordered rows.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
from xml.sax.saxutils import escape

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "crates.svg"

#: One line per crate, the role a newcomer needs; a crate not listed shows its Cargo description.
ROLES = {
    "sins-core": "the mathematics · no_std",
    "sins-rig": "turntable, IMU errors, simulator",
    "sins-log": "MCAP / PSINS session logs",
    "sins-lab": "experiment, Monte Carlo, reports",
    "sins-testkit": "test helpers (dev-only)",
    "sins-cli": "the sins binary",
    "sins-py": "Python bindings → sins_py",
    "sins-examples": "examples/",
    "sins-benches": "benches/",
}

#: Left-to-right order within a row (fewest crossings for this graph); others follow by name.
ORDER = ["sins-cli", "sins-py", "sins-examples", "sins-benches",
         "sins-lab", "sins-log", "sins-rig", "sins-testkit", "sins-core"]

BOX_W, BOX_H, GAP_X, GAP_Y, MARGIN = 212, 52, 28, 56, 20


def workspace_graph() -> tuple[dict[str, str], dict[str, set[str]], set[tuple[str, str]]]:
    """Crate descriptions, normal dependency edges between workspace crates, and the optional ones."""
    out = subprocess.run(["cargo", "metadata", "--no-deps", "--format-version", "1", "--offline"],
                         cwd=ROOT, check=True, capture_output=True, text=True).stdout
    packages = json.loads(out)["packages"]
    names = {p["name"] for p in packages}
    desc = {p["name"]: p.get("description") or "" for p in packages}
    deps: dict[str, set[str]] = {n: set() for n in names}
    optional = set()
    for p in packages:
        for d in p["dependencies"]:
            if d["name"] in names and d["kind"] is None:
                deps[p["name"]].add(d["name"])
                if d.get("optional"):
                    optional.add((p["name"], d["name"]))
    return desc, deps, optional


def reachable(deps: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = set(), list(deps[start])
    while todo:
        n = todo.pop()
        if n not in seen:
            seen.add(n)
            todo.extend(deps[n])
    return seen


def required(deps: dict[str, set[str]], optional: set[tuple[str, str]]) -> dict[str, set[str]]:
    """The dependencies without the optional ones."""
    return {a: {b for b in bs if (a, b) not in optional} for a, bs in deps.items()}


def reduce(deps: dict[str, set[str]], optional: set[tuple[str, str]]) -> set[tuple[str, str]]:
    """The edges no other path of required dependencies implies (an optional dependency implies
    nothing: without its feature the direct edge is the only one)."""
    req = required(deps, optional)
    edges = set()
    for a, bs in deps.items():
        for b in bs:
            if not any(b in reachable(req, c) for c in req[a] if c != b):
                edges.add((a, b))
    return edges


def layers(deps: dict[str, set[str]]) -> dict[str, int]:
    """Row of each crate: the length of its longest dependency path (0 for a crate with none)."""
    memo: dict[str, int] = {}

    def depth(n: str) -> int:
        if n not in memo:
            memo[n] = 1 + max((depth(d) for d in deps[n]), default=-1)
        return memo[n]

    return {n: depth(n) for n in deps}


def render(desc: dict[str, str], deps: dict[str, set[str]], optional: set[tuple[str, str]]) -> str:
    row = layers(required(deps, optional))
    top = max(row.values())
    rows: dict[int, list[str]] = {}
    for n in sorted(deps, key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n)):
        rows.setdefault(row[n], []).append(n)
    widest = max(len(r) for r in rows.values())
    width = 2 * MARGIN + widest * BOX_W + (widest - 1) * GAP_X
    legend_h = 54
    height = 2 * MARGIN + (top + 1) * BOX_H + top * GAP_Y + legend_h
    pos = {}
    for r, crates in rows.items():
        span = len(crates) * BOX_W + (len(crates) - 1) * GAP_X
        x0 = (width - span) / 2
        y = MARGIN + (top - r) * (BOX_H + GAP_Y)
        for i, n in enumerate(crates):
            pos[n] = (x0 + i * (BOX_W + GAP_X), y)

    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
           f'viewBox="0 0 {width:.0f} {height:.0f}" font-family="Helvetica, Arial, sans-serif">',
           "<title>sins: the workspace's crates and their dependencies</title>",
           '<defs><marker id="arrow" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="8" '
           'markerHeight="8" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="#555"/>'
           "</marker></defs>",
           f'<rect width="{width:.0f}" height="{height:.0f}" fill="white"/>']
    for a, b in sorted(reduce(deps, optional)):
        (xa, ya), (xb, yb) = pos[a], pos[b]
        if ya == yb:  # the same row (an optional dependency): side to side
            left = xb < xa
            x1, x2 = (xa, xb + BOX_W) if left else (xa + BOX_W, xb)
            y1 = y2 = ya + BOX_H / 2
        else:
            x1, y1, x2, y2 = xa + BOX_W / 2, ya + BOX_H, xb + BOX_W / 2, yb
        dash = ' stroke-dasharray="6,4"' if (a, b) in optional else ""
        svg.append(f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" stroke="#555" '
                   f'stroke-width="1.5"{dash} marker-end="url(#arrow)"/>')
    for n, (x, y) in sorted(pos.items()):
        dev = n == "sins-testkit"
        fill = "#f2f2f2" if dev else ("#e3eefc" if row[n] < top else "#fdf0dc")
        role = ROLES.get(n, desc[n][:32])
        svg.append(f'<rect x="{x:.1f}" y="{y:.1f}" width="{BOX_W}" height="{BOX_H}" rx="6" '
                   f'fill="{fill}" stroke="#333"/>')
        svg.append(f'<text x="{x + BOX_W / 2:.1f}" y="{y + 21:.1f}" text-anchor="middle" font-size="15" '
                   f'font-weight="bold" font-family="Menlo, Consolas, monospace">{escape(n)}</text>')
        svg.append(f'<text x="{x + BOX_W / 2:.1f}" y="{y + 40:.1f}" text-anchor="middle" font-size="12">'
                   f"{escape(role)}</text>")
    y = height - MARGIN - 22
    svg.append(f'<text x="{MARGIN}" y="{y:.1f}" font-size="12" fill="#333">An arrow: depends on '
               "(normal dependencies; those a longer path implies are left out; dashed: optional, "
               "behind a feature).</text>")
    svg.append(f'<text x="{MARGIN}" y="{y + 17:.1f}" font-size="12" fill="#333">Orange: what you run '
               "or link from outside; blue: the libraries; grey: test helpers, which every crate's "
               "tests also use.</text>")
    svg.append("</svg>")
    return "\n".join(svg) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="fail if docs/crates.svg is out of date")
    args = ap.parse_args()
    svg = render(*workspace_graph())
    if args.check:
        if not OUT.exists() or OUT.read_text(encoding="utf-8") != svg:
            print(f"{OUT.relative_to(ROOT)} is out of date: run python3 scripts/crate_graph.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(svg, encoding="utf-8")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
