"""One container for the results of evaluations and studies: a JSON body, a markdown table, save and load.

A result class is a dataclass that declares ``KIND``, ``to_dict``, ``to_markdown`` and ``from_dict``.
:class:`PairedResult` saves ``<stem>.md`` + ``<stem>.json`` (the JSON lists the markdown's SHA-256) as one
all-or-nothing save; :class:`JsonResult` saves one JSON file of ``kind`` and ``format_version``, atomically.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import ClassVar

from . import io

__all__ = ["Result", "PairedResult", "JsonResult"]


class Result:
    """The interface every result shares: ``to_dict()`` (JSON-safe), ``to_markdown()``, ``from_dict(d)``."""

    #: the ``kind`` its files carry
    KIND: ClassVar[str] = ""
    #: what it is, in words (error messages)
    WHAT: ClassVar[str] = "result"

    def to_dict(self) -> dict:
        raise NotImplementedError

    def to_markdown(self) -> str:
        raise NotImplementedError

    @classmethod
    def from_dict(cls, d: dict):
        raise NotImplementedError


class PairedResult(Result):
    """A result saved as ``<stem>.md`` and ``<stem>.json``; the JSON (``kind`` :attr:`KIND`) lists the
    markdown's SHA-256, so a later save replaces a pair it wrote and refuses any other file there."""

    #: complete a save killed after its commit point before loading
    RECOVER: ClassVar[bool] = True

    @staticmethod
    def paths(path) -> tuple[Path, Path]:
        """``(<path>.md, <path>.json)`` for a stem ``path`` (``.md``/``.json`` on it are dropped)."""
        p = Path(path)
        p = p.with_suffix("") if p.suffix in (".md", ".json") else p
        return p.with_name(p.name + ".md"), p.with_name(p.name + ".json")

    @classmethod
    def refuse_overwrite(cls, path, force: bool) -> tuple[Path, Path]:
        """The ``(md, json)`` at ``path``; FileExistsError naming a file there that a save of this kind
        did not write (or that was changed since), unless ``force``."""
        md, js = cls.paths(path)
        for target in (md, js):
            io.refuse_overwrite(target, force=force, ours=io.listed_in(js, cls.KIND), flag="--force (force=True)")
        return md, js

    def files(self, path) -> list:
        """``[(<path>.md, bytes), (<path>.json, bytes)]`` of :meth:`save`."""
        md, js = self.paths(path)
        md_file = [(md, (self.to_markdown() + "\n").encode())]
        return md_file + [(js, io.listing(self.KIND, md_file, body=io.jsonable(self.to_dict())))]

    def save(self, path, *, force: bool = False) -> tuple[Path, Path]:
        """Write ``<path>.md`` and ``<path>.json`` as one all-or-nothing save (the JSON last); a file
        there that a save of this kind did not write is refused (FileExistsError) unless ``force``."""
        self.refuse_overwrite(path, force)
        files = self.files(path)
        io.write_group([(p, lambda fh, b=b: fh.write(b)) for p, b in files])
        return files[0][0], files[1][0]

    @classmethod
    def validate(cls, d, js: Path) -> None:
        """ValueError unless ``d`` (the JSON of ``js``) is a result of this kind."""
        if not isinstance(d, dict) or d.get("kind") != cls.KIND:
            raise ValueError(f"{js} is not a {cls.WHAT} (kind {cls.KIND!r})")

    @classmethod
    def load(cls, path):
        """Read ``<path>.json`` written by :meth:`save`; ValueError naming what is wrong."""
        md, js = cls.paths(path)
        if cls.RECOVER:
            io.recover(js, [md])
        try:
            d = json.loads(js.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{js} is not valid JSON ({exc})") from None
        cls.validate(d, js)
        return cls.from_dict(d)


class JsonResult(Result):
    """A result saved as one JSON file (``to_dict`` carries ``kind`` and ``format_version``), written
    atomically and read back with both checked."""

    FORMAT_VERSION: ClassVar[int] = 1

    def save(self, path) -> Path:
        """Write the result as JSON (atomically) and return the path."""
        path = Path(path)
        text = self.json_bytes()
        io.atomic_write_bytes(path, lambda fh: fh.write(text))
        return path

    def json_bytes(self) -> bytes:
        """The bytes :meth:`save` writes (for a save of the JSON with other files, :func:`io.write_group`)."""
        return (json.dumps(self.to_dict(), indent=1, sort_keys=False) + "\n").encode("utf-8")

    @classmethod
    def load(cls, path):
        """Read a file of :meth:`save` (ValueError for a file of another kind or format); a save of it
        with other files that was killed after its commit point is completed first."""
        io.recover(Path(path))
        return cls.from_dict(io.read_kind(Path(path), cls.WHAT, cls.KIND, version=cls.FORMAT_VERSION))
