"""The TOML data files (systems, scenarios, sweep specs): the one reader.

They are data: read with tomllib, nothing in them is executed.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Dict, Type

from ..errors import ConfigError


def read_toml(path, what: str, error: Type[ConfigError] = ConfigError) -> Dict[str, Any]:
    """The parsed table of a TOML file; ``error`` (naming the file and why) when it cannot be read.

    what: the kind of file in words ("scenario file"), for the message.
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise error([f"{path}: no such file"]) from None
    except tomllib.TOMLDecodeError as e:
        raise error([f"{path}: not valid TOML: {e}"]) from None
    except OSError as e:  # a folder, no permission
        raise error([f"{path}: cannot be read as a {what} ({e.strerror or e})"]) from None
