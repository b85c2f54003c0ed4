"""A command's result folder (--out), made before the rig moves or the first file is written.

A file in the way (or in the path above), or no permission, is the user's mistake: it is named
with the flag up front, not found as a traceback by the first recording after minutes of work.
"""
from __future__ import annotations

import os
from pathlib import Path

from axisrig.errors import UserError


def out_folder(flag: str, path: str | Path) -> Path:
    """The folder at path, made with its parents; UserError naming flag when it cannot be a folder."""
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as error:
        raise UserError(f"{flag} = {path}: cannot be made a folder ({error.strerror})") from None
    return Path(path)
