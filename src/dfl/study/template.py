"""The study template that ``dfl init`` writes, and the atomic writing of it.

The template is a file of the package (``dfl/data/template.toml``): the paper's
scenario on the built-in PUMA 560 with every other key shown in comments (a test
checks that every key it shows exists and every key of the schema is shown).
"""

from __future__ import annotations

import os
import tempfile
from importlib import resources
from pathlib import Path

__all__ = ["template_text", "write_template", "template_target"]


def template_text() -> str:
    """The fully commented study template that ``dfl init`` writes (a valid study)."""
    return (resources.files("dfl") / "data" / "template.toml").read_text()


def template_target(path: str | Path) -> Path:
    """The file that :func:`write_template` writes for ``path``.

    An existing folder gets ``study.toml`` inside it; any other ``path`` is the file itself,
    whose name ends in ``.toml`` unless it exists already (a new name without it, such as
    ``newfolder``, is more likely a folder meant to be created than a study file's name;
    ``dfl init`` creates no folders).

    Raises
    ------
    ValueError
        ``path`` does not exist, and its name does not end in ``.toml``.
    """
    path = Path(path)
    if path.is_dir():
        return path / "study.toml"
    if path.suffix.lower() != ".toml" and not path.exists() and not path.is_symlink():
        raise ValueError(f"{path} is not a folder, and a new study file's name ends in .toml: give "
                         f"{path.with_suffix('.toml')} to write that file, or create the folder first (mkdir "
                         f"{path}) to write {path / 'study.toml'} in it")
    return path


def write_template(path: str | Path = "study.toml", *, force: bool = False, text: str | None = None) -> Path:
    """Write :func:`template_text` (or ``text``) to ``path`` atomically.

    ``path`` is the file (its name ends in ``.toml``), or an existing folder, which gets
    ``study.toml`` (:func:`template_target`).

    The text goes to a temporary file in the target folder, which then takes the
    target's name in one step (``os.link`` without ``force``, ``os.replace`` with
    it), so a reader never sees half a file and an existing file is never
    overwritten unless ``force`` is true.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    FileExistsError
        ``path`` exists and ``force`` is false.
    FileNotFoundError
        The target folder does not exist.
    ValueError
        ``path`` is new and its name does not end in ``.toml`` (:func:`template_target`).
    """
    path = template_target(path)
    if path.exists() and not force:
        raise FileExistsError(f"{path} already exists; use --force to overwrite it")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"folder {folder} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(template_text() if text is None else text)
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file the usual permissions
        if force:
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path)  # atomic and never overwrites
            except FileExistsError:
                raise FileExistsError(f"{path} already exists; use --force to overwrite it") from None
            except OSError:  # no hard links on this file system
                if path.exists():
                    raise FileExistsError(f"{path} already exists; use --force to overwrite it") from None
                os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
