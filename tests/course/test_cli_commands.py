"""Every command-line parser lives in ``cli/``: the notebook tools, ``playground`` and ``load-phase`` are
subcommands of ``python -m gentlegrasp_min``."""

from __future__ import annotations

import nbformat

from gentlegrasp_min.cli import build_parser, main
from gentlegrasp_min.course import notebooks as nbt

SOURCE = nbt.notebook_dir() / "00_overview.ipynb"


def test_moved_commands_are_subcommands():
    parser = build_parser()
    for argv in (["load-phase"], ["playground"], ["student-run", str(SOURCE)], ["strip", str(SOURCE)],
                 ["from-percent", "a.py", "b.ipynb"], ["to-percent", "a.ipynb", "b.py"]):
        assert callable(parser.parse_args(argv).func), argv


def test_percent_round_trip_and_strip(tmp_path):
    script, back = tmp_path / "nb.py", tmp_path / "nb.ipynb"
    assert main(["to-percent", str(SOURCE), str(script)]) == 0
    assert script.read_text() == nbt.to_percent(nbt.read(SOURCE))
    assert main(["from-percent", str(script), str(back)]) == 0
    assert [(c.cell_type, c.source) for c in nbt.read(back).cells] == \
        [(c.cell_type, c.source) for c in nbt.read(SOURCE).cells]
    nb = nbt.read(back)
    code = next(c for c in nb.cells if c.cell_type == "code")
    code.outputs = [nbformat.v4.new_output("stream", text="hi\n")]
    code.execution_count = 3
    nbt.write(nb, back)
    assert nbt.output_problems(nbt.read(back))
    assert main(["strip", str(back)]) == 0
    assert nbt.output_problems(nbt.read(back)) == []


def test_course_modules_hold_no_parser():
    from gentlegrasp_min.course import grading, lab, notebooks, playground

    for module in (grading, lab, notebooks, playground):
        assert not hasattr(module, "main"), module.__name__
        assert "argparse" not in vars(module), module.__name__
