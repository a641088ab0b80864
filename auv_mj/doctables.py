"""The tables of ``docs/scenarios.md`` that come from declarations, never typed twice.

- the ``[controller]`` keys of each built-in controller, from its ``Params`` declarations
  (:func:`auv_mj.controllers.param`: default, unit, allowed range, meaning);
- the columns of ``timeseries.csv``, from the signal schema (:mod:`auv_mj.signals`);
- the ``[six_dof]`` keys of a 6-DOF vehicle's scenario
  (:class:`auv_mj.controllers.depth.DepthParams`).

Each table sits in the page between ``<!-- generated: NAME -->`` and ``<!-- /generated -->``;
``python -m auv_mj.doctables`` rewrites them (``--check`` exits 1 if the page is stale, which
``tests/test_doctables.py`` asserts never happens).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from auv_mj import controllers
from auv_mj.controllers.base import declared
from auv_mj.controllers.depth import ALLOCATIONS, DepthParams
from auv_mj.signals import CURRENT_SIGNALS, LOOP_SIGNALS, SIX_DOF_SIGNALS, Signal

PAGE = Path(__file__).resolve().parent.parent / "docs" / "scenarios.md"
_BLOCK = re.compile(r"(<!-- generated: (\S+) -->\n)(.*?)(<!-- /generated -->)", re.S)


CONTROLLER_HEADER = ("key", "default", "unit", "allowed", "meaning")


def controller_rows(kind: str) -> list[tuple[str, str, str, str, str]]:
    """The ``[controller]`` keys of ``kind`` as :data:`CONTROLLER_HEADER` rows, ``kind``
    first: the table of docs/scenarios.md and of ``auv-mj controllers``."""
    cls = controllers.get(kind)
    defaults = cls.keys()
    rows = [("controller.kind", f'"{kind}"', "", "", cls.description)]
    for f in declared(cls.Params):
        m = f.metadata
        rows.append(
            (f"controller.{f.name}", repr(defaults[f.name]), m["unit"], m["range"].text(), m["doc"])
        )
    return rows


def controller_table(kind: str) -> str:
    """The ``[controller]`` keys of ``kind`` as a Markdown table (:func:`controller_rows`)."""
    lines = ["| " + " | ".join(CONTROLLER_HEADER) + " |", "| --- | --- | --- | --- | --- |"]
    for key, default, unit, allowed, meaning in controller_rows(kind):
        cells = (f"`{key}`", f"`{default}`", unit, allowed, _cell(meaning))
        lines.append("|" + "|".join(f" {c} " if c else " " for c in cells) + "|")
    return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _signal_rows(signals: tuple[Signal, ...]) -> list[str]:
    return [f"| `{s.name}` | {s.unit or '-'} | {_cell(s.description)} |" for s in signals]


def signals_table() -> str:
    """The columns of ``timeseries.csv``: the loop's, then each built-in controller's."""
    lines = ["| column | unit | meaning |", "| --- | --- | --- |", *_signal_rows(LOOP_SIGNALS)]
    for kind in controllers.registry.builtin_kinds():
        cls = controllers.get(kind)
        lines.append(f"| *{kind} runs add* | | |")
        lines += _signal_rows(cls.signals)
    lines.append("| *runs on a 6-DOF vehicle add (after the controller's)* | | |")
    lines += _signal_rows(SIX_DOF_SIGNALS)
    lines.append("| *runs with an ocean current add (last)* | | |")
    lines += _signal_rows(CURRENT_SIGNALS)
    return "\n".join(lines) + "\n"


def six_dof_table() -> str:
    """The ``[six_dof]`` keys of a 6-DOF vehicle's scenario, from :class:`DepthParams`."""
    lines = [
        "| key | default | unit | allowed | meaning |",
        "| --- | --- | --- | --- | --- |",
        f'| `six_dof.allocation` | `"fins"` | | {", ".join(sorted(ALLOCATIONS))} | how '
        "(tau_u, tau_r) reach the vehicle: propeller and rudder, or the paper's ideal force "
        "and moment |",
    ]
    defaults = DepthParams()
    for f in declared(DepthParams):
        m = f.metadata
        lines.append(
            f"| `six_dof.{f.name}` | `{getattr(defaults, f.name)!r}` | {m['unit']} | "
            f"{m['range'].text()} | {_cell(m['doc'])} |"
        )
    return "\n".join(lines) + "\n"


def tables() -> dict[str, str]:
    out = {"columns": signals_table(), "six-dof": six_dof_table()}
    for kind in controllers.registry.builtin_kinds():
        out[f"controller-{kind}"] = controller_table(kind)
    return out


def render(text: str) -> str:
    """``text`` with every generated block replaced by its current table."""
    known = tables()

    def block(match: re.Match) -> str:
        name = match.group(2)
        if name not in known:
            raise KeyError(f"{PAGE.name}: unknown generated table {name!r}; known: {sorted(known)}")
        return match.group(1) + known[name] + match.group(4)

    return _BLOCK.sub(block, text)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m auv_mj.doctables", description=__doc__.split("\n")[0]
    )
    p.add_argument("--check", action="store_true", help="exit 1 if the page is stale")
    args = p.parse_args(argv)
    text = PAGE.read_text(encoding="utf-8")
    new = render(text)
    if args.check:
        if new != text:
            print(f"{PAGE} is stale: run python -m auv_mj.doctables", file=sys.stderr)
            return 1
        return 0
    if new != text:
        PAGE.write_text(new, encoding="utf-8")
        print(f"rewrote the generated tables of {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
