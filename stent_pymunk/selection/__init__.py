"""Device selection on a patient's landing zone: IFU-first sizing plus an advisory simulation.

* :mod:`~stent_pymunk.selection.records`: the result records (``selection.json``);
* :mod:`~stent_pymunk.selection.pipeline`: :func:`select_devices` (sections -> anatomy ->
  IFU lights -> one simulation per distinct stent diameter, in memory);
* :mod:`~stent_pymunk.selection.report`: the terminal table, CSV/JSON rows, the pictures;
* :mod:`~stent_pymunk.selection.cli`: the ``select`` and ``devices`` commands.

Not for clinical use.
"""

from .cli import add_select_arguments, run_select_command
from .pipeline import select_devices
from .records import NECK_MEASURES, SCHEMA, SCHEMA_VERSION, Candidate, SelectionResult, SimRun
from .report import format_selection_table, selection_rows, write_selection_outputs

__all__ = [
    "NECK_MEASURES",
    "SCHEMA",
    "SCHEMA_VERSION",
    "Candidate",
    "SelectionResult",
    "SimRun",
    "select_devices",
    "format_selection_table",
    "selection_rows",
    "write_selection_outputs",
    "add_select_arguments",
    "run_select_command",
]
