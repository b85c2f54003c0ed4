"""A command's result folder (--out), made before the rig moves or the first file is written.

A file in the way (or in the path above), or no permission, is the user's mistake: it is named
with the flag up front, not found as a traceback by the first recording after minutes of work.
A command that then fails before it wrote anything there (a refusal inside a stream, a bad
section of the rig file) leaves no empty folder behind: the folders it made are removed while
they are still empty, so that bad input leaves nothing, as a result file is whole or not at all.
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path

from axisrig.errors import UserError


@contextlib.contextmanager
def out_folder(flag: str, path: str | Path):
    """The folder at path, made with its parents, for the block; UserError naming flag when it cannot be
    a folder. Leaving the block by an exception removes the folders made here that are still empty."""
    path = Path(path)
    made = [folder for folder in (path, *path.parents) if not folder.exists()]   # the leaf first
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as error:
        raise UserError(f"{flag} = {path}: cannot be made a folder ({error.strerror})") from None
    try:
        yield path
    except BaseException:
        for folder in made:
            try:
                folder.rmdir()
            except OSError:   # not empty (a recording went there): kept, and the folders above it
                break
        raise
