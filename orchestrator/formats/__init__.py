"""The file formats the tools write and read, one module per format, each with its writer
and its reader side by side:

- :mod:`.crosscheck`: the FMI cross-check layout: signals as CSV (``"time"`` first) and
  the experiment settings of a reference (``_ref.opt``);
- :mod:`.ssv`: the SSP 1.0 parameter set (``.ssv``), standalone or inline in an SSD;
- :mod:`.ls_ref`: the FMI-LS-REF layout of reference files inside an FMU, with its manifest.

A file that does not read raises :class:`FormatError` (a ConfigError: exit 2) listing
every problem found, each naming the file (and the line where there is one).
"""

from __future__ import annotations

from ..errors import ConfigError


class FormatError(ConfigError):
    """A file does not read in its format: ``problems`` names the file, the line and what is wrong."""

    kind = "file"
