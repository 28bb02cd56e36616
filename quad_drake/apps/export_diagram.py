"""Writes <scenario>.dot and .svg, the Diagram of every named scenario.

The .dot text is Drake's GetGraphvizString with the process-dependent system ids renumbered
in order of appearance, so the files only change when the wiring does; tests fail when the
committed files in diagrams/ are stale, and --write-committed refreshes them (by default
the files go to out/diagrams/, outside the tracked files). SVG needs Graphviz's `dot`
(Debian package graphviz).

    python apps/export_diagram.py [--out DIR | --write-committed] [--scenario NAME ...]
"""

import argparse
import re
import shutil
import subprocess
from pathlib import Path

from quad_drake import MODELS_DIR
from quad_drake.cli import fail
from quad_drake.planning.commands import Teleop
from quad_drake.scenario import load_scenario, scenario_names
from quad_drake.simulation.diagram_builder import make_diagram
from quad_drake.visualization.meshcat_server import start_meshcat

DIAGRAMS_DIR = MODELS_DIR.parent / "diagrams"
"""The committed diagrams (--write-committed)."""
DEFAULT_OUT = Path("out") / "diagrams"
"""The default output folder, relative to the working directory."""
MAX_DEPTH = 2
"""Depth of sub-Diagrams GetGraphvizString expands."""


def _graphviz_ids(text: str) -> dict:
    """{graphviz id: system name}, read from the node and cluster labels of the text."""
    names = {}
    pending = None
    for line in text.splitlines():
        node = re.match(r"^(?:s|subgraph cluster)(\d+)(?:diagram)? ", line + " ")
        if node and ("[" in line or "diagram" in line):
            pending = node.group(1)
        name = re.match(r"^name=(.+)$", line.strip())
        if name and pending is not None:
            names.setdefault(pending, re.sub(r"\W", "_", name.group(1)))
            pending = None
    return names


def normalized_graphviz(diagram) -> str:
    """GetGraphvizString with process-dependent system ids replaced by system names and the
    edges sorted, so the text changes only when the wiring does."""
    text = diagram.GetGraphvizString(max_depth=MAX_DEPTH)
    names = _graphviz_ids(text)

    def rename(match):
        number = match.group(2)
        return match.group(1) + names[number] if number in names else match.group(0)

    # (clusters<id>in / out: a sub-Diagram's exported ports.)
    lines = [re.sub(r"\b(clusters|s|cluster|_)(\d+)", rename, line) for line in text.splitlines()]
    output, edges = [], []
    for line in lines + [""]:
        if "->" in line:
            edges.append(line)
            continue
        output.extend(sorted(edges))
        edges = []
        output.append(line)
    return "\n".join(output[:-1]) + "\n"


def export(names, out_dir: Path) -> None:
    """Writes <name>.dot and .svg in out_dir for each named scenario (exits 2 without
    Graphviz's dot, after the first .dot)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    dot = shutil.which("dot")
    for name in names:
        scenario = load_scenario(scenario_name=name)
        # The browser-driven scenario's command source lives on a Meshcat page.
        meshcat = start_meshcat(announce=False) if isinstance(scenario.command, Teleop) else None
        sim = make_diagram(scenario, meshcat=meshcat)
        dot_text = normalized_graphviz(sim.diagram)
        dot_path = out_dir / f"{name}.dot"
        dot_path.write_text(dot_text)
        if dot is None:
            fail("Graphviz 'dot' not found (apt-get install graphviz) - wrote only .dot files")
        svg = subprocess.run(
            [dot, "-Tsvg"], input=dot_text, capture_output=True, text=True, check=True
        ).stdout
        (out_dir / f"{name}.svg").write_text(svg)
        print(f"wrote {dot_path} and .svg")


def main(argv: list[str] | None = None) -> int:
    """python apps/export_diagram.py (quad-export-diagram): 0, or 2 on bad input."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--out", type=Path, default=None, help=f"output folder (default {DEFAULT_OUT})"
    )
    parser.add_argument(
        "--write-committed",
        action="store_true",
        help="write the committed diagrams/ of the checkout (tracked files)",
    )
    parser.add_argument(
        "--scenario",
        action="append",
        default=None,
        help="only this scenario (repeatable); default: all",
    )
    args = parser.parse_args(argv)
    names = args.scenario or scenario_names()
    unknown = sorted(set(names) - set(scenario_names()))
    if unknown:
        fail(f"--scenario: unknown scenario(s) {', '.join(unknown)}")
    if args.write_committed and args.out is not None:
        fail("--write-committed: writes diagrams/; give it or --out, not both")
    export(names, DIAGRAMS_DIR if args.write_committed else args.out or DEFAULT_OUT)
    return 0
