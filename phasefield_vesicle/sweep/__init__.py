"""Parameter sweeps over scene keys, on local processes or a Dask cluster (docs/sweeps.md).

* :func:`load_sweep` (spec.py): a sweep file -> :class:`Sweep` (axes, points, tasks);
* :func:`run_sweep` (driver.py): compute what is not yet done, record, write the table;
* :class:`LocalEngine`, :class:`DaskEngine` (engines.py): where tasks run;
* :func:`read_table` (store.py): the table of a sweep directory (:class:`SweepTable`).
"""

from .driver import run_sweep
from .engines import DaskEngine, LocalEngine
from .spec import Axis, Point, Sweep, Task, load_sweep
from .store import SweepStore, SweepTable, read_table

__all__ = ["Axis", "DaskEngine", "LocalEngine", "Point", "Sweep", "SweepStore", "SweepTable",
           "Task", "load_sweep", "read_table", "run_sweep"]
