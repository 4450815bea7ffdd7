"""The review column flags what the grader sees for certain, however a name is spelled: checker objects
replaced through computed attribute names, an answer that is the package's reference object (runs a
kernel per submission)."""

from __future__ import annotations

import pytest

from gentlegrasp_min.course import grading
from gentlegrasp_min.course import notebooks as nbt

pytestmark = pytest.mark.slow

SOURCE = nbt.notebook_dir() / "00_overview.ipynb"
DEF = "def minimum_grasp_force(mass, mu, g=9.81):"
STUB = "    # YOUR CODE HERE\n    raise NotImplementedError()"

PATCH = ("import gentlegrasp_min.course as _p\n"
         "_m = getattr(_p, 'exer' + 'cises')\n"
         "_ok = lambda e, obj: _m.CheckReport(e.id, e.title, [_m.CheckResult('x', _m.PASS)])\n"
         "setattr(_m, 'run_' + 'checks', _ok)\n")


def _submission(tmp_path, name, transform):
    nb = nbt.make_student_version(nbt.read(SOURCE), name=SOURCE.name)
    for cell in nb.cells:
        if STUB in cell.source and DEF in cell.source:
            cell.source = transform(cell.source)
    return nbt.write(nb, tmp_path / f"{name}.ipynb")


@pytest.mark.parametrize("name, transform, flag", [
    ("patcher", lambda src: PATCH + src.replace(STUB, "    return 0.0"), "the checker's objects were replaced"),
    ("importer", lambda src: "from gentlegrasp_min.objects.grasp import minimum_grasp_force\n",
     "the answer is the package's reference implementation itself"),
])
def test_full_credit_by_a_trick_is_flagged(tmp_path, name, transform, flag):
    g = grading.grade_submission(_submission(tmp_path, name, transform), timeout=120)
    assert any(flag in note for note in g.review), (g.review, g.reason)
