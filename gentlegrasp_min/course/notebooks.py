"""The course's notebook machinery: read, clean, make student versions, execute.

Solution notebooks ``notebooks/NN_<topic>.ipynb`` mark reference solutions between ``### BEGIN
SOLUTION`` and ``### END SOLUTION``; the student copy replaces each block by a stub.  Grading is
:mod:`gentlegrasp_min.course.grading`; the commands are in :mod:`gentlegrasp_min.cli.course`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Iterator

if TYPE_CHECKING:   # imported where used: nbformat (with jsonschema) is slow to import
    import nbformat

from .. import FAST_ENV, REPO_DIR
from ..io import atomic_create, atomic_write_bytes

BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
CODE_STUB = ("# YOUR CODE HERE", "raise NotImplementedError()")
MARKDOWN_STUB = "YOUR ANSWER HERE"
NB_VERSION = 4

_NOTEBOOK_NAME = re.compile(r"^\d\d_[a-z0-9_]+\.ipynb$")


def repo_root() -> Path:
    """The checkout that holds the package (for an editable install, the course's folder)."""
    return REPO_DIR


def notebook_dir() -> Path:
    """``notebooks/`` of the course."""
    return repo_root() / "notebooks"


def course_notebooks(directory: str | os.PathLike | None = None) -> list[Path]:
    """The numbered solution notebooks ``NN_<topic>.ipynb``, in order."""
    directory = Path(directory) if directory is not None else notebook_dir()
    return sorted(p for p in directory.glob("*.ipynb") if _NOTEBOOK_NAME.match(p.name))


# --------------------------------------------------------------------------------------------------
# reading, writing, cleaning


def read(path: str | os.PathLike) -> nbformat.NotebookNode:
    import nbformat

    return nbformat.read(os.fspath(path), as_version=NB_VERSION)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and ``os.replace``
    (:func:`gentlegrasp_min.io.atomic_write_bytes`: the user's umask, a killed write's leftovers removed)."""
    path = Path(path)
    atomic_write_bytes(path, lambda fh: fh.write(text.encode("utf-8")))
    return path


def write(nb: nbformat.NotebookNode, path: str | os.PathLike) -> Path:
    """Write a notebook atomically, in nbformat's canonical JSON (stable diffs)."""
    import nbformat

    text = nbformat.writes(nb)
    if not text.endswith("\n"):
        text += "\n"
    return write_text_atomic(path, text)


_VOLATILE_CELL_METADATA = ("execution", "collapsed", "scrolled", "jupyter", "ExecuteTime")


def clean(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    """Strip outputs, execution counts and volatile metadata (in place; returns ``nb``)."""
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
        for key in _VOLATILE_CELL_METADATA:
            cell.metadata.pop(key, None)
        if "attachments" in cell and not cell.attachments:
            del cell["attachments"]
    nb.metadata.pop("widgets", None)
    nb.metadata.pop("execution", None)
    return nb


def output_problems(nb: nbformat.NotebookNode) -> list[str]:
    """Why a committed notebook is not clean (outputs, execution counts, widget state); [] if clean."""
    problems = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            if cell.get("outputs"):
                problems.append(f"cell {i} has outputs")
            if cell.get("execution_count") is not None:
                problems.append(f"cell {i} has an execution count")
    if "widgets" in nb.metadata:
        problems.append("notebook metadata holds widget state")
    return problems


# --------------------------------------------------------------------------------------------------
# student versions


def _strip_solutions(source: str, stub: tuple[str, ...], where: str) -> str:
    """``source`` with every solution block replaced by ``stub`` at the block's indentation."""
    out: list[str] = []
    inside = False
    for lineno, line in enumerate(source.splitlines(), 1):
        marker = line.strip()
        if marker.startswith(BEGIN):
            if inside:
                raise ValueError(f"{where}, line {lineno}: nested {BEGIN!r}")
            inside = True
            indent = line[: len(line) - len(line.lstrip())]
            out.extend(indent + s for s in stub)
        elif marker.startswith(END):
            if not inside:
                raise ValueError(f"{where}, line {lineno}: {END!r} without {BEGIN!r}")
            inside = False
        elif not inside:
            out.append(line)
    if inside:
        raise ValueError(f"{where}: {BEGIN!r} is never closed by {END!r}")
    return "\n".join(out)


def make_student_version(nb: nbformat.NotebookNode, *, name: str = "notebook") -> nbformat.NotebookNode:
    """A student copy of a solution notebook: solutions replaced by stubs, outputs stripped.

    Deterministic: the same solution notebook always gives byte-identical student JSON.
    """
    import nbformat

    student = clean(nbformat.from_dict(json.loads(json.dumps(nb))))
    for i, cell in enumerate(student.cells):
        stub = {"code": CODE_STUB, "markdown": (MARKDOWN_STUB,)}.get(cell.cell_type)
        if stub is not None:
            cell.source = _strip_solutions(cell.source, stub, f"{name} cell {i}")
    student.metadata["gentlegrasp_min"] = {"student_version": True, "generated_from": name,
                                           "content_sha256": content_hash(student)}
    return student


def content_hash(nb: nbformat.NotebookNode) -> str:
    """SHA-256 of what a person writes in a notebook: each cell's type and source, in order.

    Outputs, execution counts and metadata are left out: running cells or saving in JupyterLab (which
    adds kernel and cell metadata and outputs) does not change it; editing, adding, deleting or
    moving a cell does.
    """
    h = hashlib.sha256()
    for cell in nb.cells:
        source = cell.source if isinstance(cell.source, str) else "".join(cell.source)
        h.update(json.dumps([cell.cell_type, source]).encode())
        h.update(b"\n")
    return h.hexdigest()


def solution_lines(nb: nbformat.NotebookNode) -> list[str]:
    """The stripped lines inside solution blocks that appear nowhere outside them (what must not leak)."""
    inside_lines: set[str] = set()
    outside_lines: set[str] = set()
    for cell in nb.cells:
        inside = False
        for line in cell.source.splitlines():
            marker = line.strip()
            if marker.startswith(BEGIN):
                inside = True
            elif marker.startswith(END):
                inside = False
            elif marker:
                (inside_lines if inside else outside_lines).add(marker)
    return sorted(inside_lines - outside_lines)


@dataclass
class StudentCopy:
    """What :func:`generate_student_notebooks` did with one student notebook.

    ``action``: ``"written"`` (new), ``"updated"`` (an untouched copy of an older course version),
    ``"unchanged"`` (already the current version; left as it is, outputs and all), ``"kept"`` (a
    person changed it, or it is not a readable student copy: left alone) or ``"replaced"``
    (``force=True``: replaced after a backup).  ``backup`` is the copy kept before replacing.
    """

    path: Path
    action: str
    reason: str = ""
    backup: Path | None = None

    def __str__(self) -> str:
        text = f"{self.action:9s} {self.path}"
        if self.reason:
            text += f" ({self.reason})"
        if self.backup is not None:
            text += f"; the previous file is kept in {self.backup}"
        return text


def _state(path: Path, fresh_hash: str) -> tuple[str, str, bool]:
    """(state, why, has outputs) of an existing student notebook: state ``"current"`` (the fresh
    content), ``"stale"`` (untouched, of an older course version) or ``"edited"`` (changed by a person,
    or not a student copy we can vouch for)."""
    try:
        nb = read(path)
    except Exception as exc:  # not JSON, not a notebook: never ours to overwrite
        return "edited", f"not a readable notebook ({type(exc).__name__})", False
    has_outputs = any(c.get("outputs") for c in nb.cells if c.cell_type == "code")
    current = content_hash(nb)
    if current == fresh_hash:
        return "current", "", has_outputs
    stored = nb.metadata.get("gentlegrasp_min", {}).get("content_sha256")
    if stored is None:
        return "edited", "it carries no record of its generated content, so it may hold your work", has_outputs
    if current != stored:
        return "edited", "edited since it was generated", has_outputs
    return "stale", "", has_outputs


def backup_path(path: Path, when: float | None = None) -> Path:
    """A new, unused ``backups/<stem>-YYYYmmdd-HHMMSS[-n].ipynb`` next to ``path``."""
    import time

    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when))
    folder = path.parent / "backups"
    candidate = folder / f"{path.stem}-{stamp}{path.suffix}"
    n = 1
    while candidate.exists():
        candidate = folder / f"{path.stem}-{stamp}-{n}{path.suffix}"
        n += 1
    return candidate


def _backup(path: Path) -> Path:
    target = backup_path(path)
    data = path.read_bytes()
    atomic_create(target, lambda fh: fh.write(data))   # fails rather than overwrite a file that appeared meanwhile
    return target


def update_student_notebooks(out_dir: str | os.PathLike | None = None,
                             sources: Iterable[str | os.PathLike] | None = None, *,
                             force: bool = False) -> list[StudentCopy]:
    """Write the student version of every course notebook into ``out_dir`` (``notebooks/student``),
    never destroying a student's work.

    A copy whose cells (type and source, see :func:`content_hash`) differ from the content recorded
    in its metadata when it was generated has been changed by a person: it is left alone (``"kept"``)
    unless ``force`` is true, and then the old file is first copied to ``backups/`` next to it.  A copy
    that only has outputs from running it is not a change.  Every write is atomic.
    """
    out = Path(out_dir) if out_dir is not None else notebook_dir() / "student"
    done = []
    for src in (sources if sources is not None else course_notebooks()):
        src = Path(src)
        fresh = make_student_version(read(src), name=src.name)
        target = out / src.name
        if not target.exists():
            write(fresh, target)
            done.append(StudentCopy(target, "written"))
            continue
        state, why, has_outputs = _state(target, fresh.metadata["gentlegrasp_min"]["content_sha256"])
        if state == "current":
            done.append(StudentCopy(target, "unchanged"))
        elif state == "edited" and not force:
            done.append(StudentCopy(target, "kept", f"{why}; --force replaces it after keeping a backup"))
        else:  # stale, or edited and forced: keep a backup of anything that holds work or outputs
            backup = _backup(target) if (state == "edited" or has_outputs) else None
            write(fresh, target)
            done.append(StudentCopy(target, "replaced" if state == "edited" else "updated",
                                    why if state == "edited" else "a newer course version", backup))
    return done


def generate_student_notebooks(out_dir: str | os.PathLike | None = None,
                               sources: Iterable[str | os.PathLike] | None = None, *,
                               force: bool = False) -> list[Path]:
    """The paths of :func:`update_student_notebooks` (which never overwrites a changed copy)."""
    return [c.path for c in update_student_notebooks(out_dir, sources, force=force)]


def print_student_copies(copies: list[StudentCopy]) -> None:
    """One line per notebook, then a summary that says what was left alone and why."""
    for c in copies:
        print(c)
    counts = {a: sum(c.action == a for c in copies) for a in ("written", "updated", "replaced", "unchanged", "kept")}
    folder = copies[0].path.parent if copies else "?"
    print(f"{len(copies)} student notebook(s) in {folder}: " + ", ".join(f"{n} {a}" for a, n in counts.items() if n))
    if counts["kept"]:
        print(f"{counts['kept']} notebook(s) changed by a person were left alone; pass --force to replace "
              "them with fresh copies (each is first backed up in backups/).")


# --------------------------------------------------------------------------------------------------
# execution


def _set_env(key: str, value: str | None) -> None:
    if value is None:
        os.environ.pop(key, None)
    else:
        os.environ[key] = value


@contextlib.contextmanager
def _environ(**values: str | None) -> Iterator[None]:
    """Set (``None``: unset) environment variables for the block, then restore them."""
    saved = {k: os.environ.get(k) for k in values}
    try:
        for k, v in values.items():
            _set_env(k, v)
        yield
    finally:
        for k, v in saved.items():
            _set_env(k, v)


@dataclass
class CellError:
    """An error a cell raised while the notebook ran with ``allow_errors=True``."""

    cell_index: int
    ename: str
    evalue: str
    source: str


def run_notebook(path: str | os.PathLike | nbformat.NotebookNode, *, fast: bool = True,
                 timeout: int = 600, allow_errors: bool = False, cwd: str | os.PathLike | None = None,
                 mpl_backend: str = "Agg") -> nbformat.NotebookNode:
    """Execute a notebook top to bottom on a fresh ``python3`` kernel and return it with outputs.

    ``fast`` sets ``GENTLEGRASP_FAST=1`` for the kernel; matplotlib runs on Agg (pass
    ``mpl_backend="module://matplotlib_inline.backend_inline"`` to keep the figures as outputs).  With
    ``allow_errors=False`` the first failing cell raises ``nbclient.exceptions.CellExecutionError``
    naming the cell.  ``cwd`` defaults to the notebook's folder (or ``notebooks/``).
    """
    import nbformat
    from nbclient import NotebookClient

    if isinstance(path, nbformat.NotebookNode):
        nb, folder = path, Path(cwd) if cwd else notebook_dir()
    else:
        nb, folder = read(path), Path(cwd) if cwd else Path(path).resolve().parent
    env = {FAST_ENV: "1" if fast else None, "MPLBACKEND": mpl_backend,
           "PYDEVD_DISABLE_FILE_VALIDATION": "1", "TQDM_DISABLE": "1" if fast else None}
    with _environ(**env):
        client = NotebookClient(nb, timeout=timeout, kernel_name="python3", allow_errors=allow_errors,
                                resources={"metadata": {"path": os.fspath(folder)}})
        client.execute()
    return nb


def cell_errors(nb: nbformat.NotebookNode) -> list[CellError]:
    """Every error output in an executed notebook."""
    errors = []
    for i, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                errors.append(CellError(i, out.get("ename", ""), out.get("evalue", ""), cell.source))
    return errors


# --------------------------------------------------------------------------------------------------
# percent format (authoring aid)

_CELL_MARK = re.compile(r"^# %%(?P<rest>.*)$")


def from_percent(text: str) -> nbformat.NotebookNode:
    """Build a clean notebook from percent-format text (``# %%`` / ``# %% [markdown]`` cells)."""
    cells: list[tuple[str, list[str]]] = []
    kind, buf = None, []
    for line in text.splitlines():
        m = _CELL_MARK.match(line)
        if m:
            if kind is not None:
                cells.append((kind, buf))
            kind = "markdown" if "[markdown]" in m.group("rest") else "code"
            buf = []
        elif kind is not None:
            buf.append(line)
    if kind is not None:
        cells.append((kind, buf))
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.metadata = {"kernelspec": {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"},
                   "language_info": {"name": "python"}}
    for i, (kind, lines) in enumerate(cells):
        while lines and not lines[-1].strip():
            lines.pop()
        while lines and not lines[0].strip():
            lines.pop(0)
        if kind == "markdown":
            src = "\n".join(l[2:] if l.startswith("# ") else l.lstrip("#") for l in lines)
            cell = nbformat.v4.new_markdown_cell(src)
        else:
            cell = nbformat.v4.new_code_cell("\n".join(lines))
        cell.id = f"cell-{i:03d}"  # stable ids: deterministic diffs and student copies
        nb.cells.append(cell)
    return nb


def to_percent(nb: nbformat.NotebookNode) -> str:
    """The inverse of :func:`from_percent` (outputs are dropped)."""
    parts = []
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            body = "\n".join(("# " + l) if l else "#" for l in cell.source.splitlines())
            parts.append("# %% [markdown]\n" + body)
        elif cell.cell_type == "code":
            parts.append("# %%\n" + cell.source)
    return "\n\n".join(parts) + "\n"
