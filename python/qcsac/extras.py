"""Optional dependencies, named by the extra that installs them.

``require("imageio_ffmpeg", "video", "MP4 output")`` imports the module or raises
``MissingExtraError`` whose message is the one line a user needs:
``MP4 output needs imageio_ffmpeg: pip install 'qcsac[video]'``.
"""

from __future__ import annotations

import importlib
from types import ModuleType


class MissingExtraError(ImportError):
    """An optional package is not installed; the message names the extra that installs it."""


def require(module: str, extra: str, purpose: str) -> ModuleType:
    """The imported ``module``, or ``MissingExtraError`` saying which extra brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise MissingExtraError(f"{purpose} needs {module.split('.')[0]}: pip install 'qcsac[{extra}]'") from err


def available(module: str) -> bool:
    """Whether ``module`` imports here."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True
