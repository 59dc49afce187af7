"""Results folders: where a run may write, how it is staged, locked and moved into place.

Rules (docs/guide.md, "Output files"):

* A run writes into a hidden staging folder ``.<name>.partial`` next to its target, which also
  keeps its checkpoint (``.soadwa/``). At the end the staging folder is renamed into place.
* The target may be missing, an empty folder or a soadwa results folder (its ``manifest.json``
  says ``"tool": "soadwa"``). Anything else (a folder holding other files, a file, a symbolic
  link, the current folder or one that contains it, a path that cannot be written) is refused
  before any trial runs, and nothing is touched.
* A target that already holds finished results (a run's, a sweep's, a reproduction's) is refused
  before any trial runs, so that no finished run is replaced by accident: ``force`` replaces it,
  and ``resume`` continues an interrupted run to it (its staging folder holds the checkpoint).
  Folders nested in a staging folder (a sweep's points, a reproduction's experiments) are their
  caller's, which passed this check.
* A results folder is replaced only when every file in it is one soadwa wrote: those the manifest
  lists, and those that ``soadwa stats`` and ``soadwa plot`` add. With ``force``, a results folder
  holding other files is replaced too, and those files are carried over into the new folder
  at the same places. soadwa never deletes a file it did not write.
* While a run lives it holds an exclusive ``flock`` on ``.<name>.lock`` next to the target, so a
  second run to the same target is refused at once. The kernel drops the lock when the process
  dies, whatever kills it.
* Staging folders record their owner (pid, process start time). A new run removes the stale
  ones of its target (those whose owner is dead), unless it resumes one.

The modules: :mod:`~soadwa_cli.outputs.names` (the names of a folder's parts),
:mod:`~soadwa_cli.outputs.contents` (what a folder holds, whether it may receive results),
:mod:`~soadwa_cli.outputs.owners` (owner records and the lock),
:mod:`~soadwa_cli.outputs.removal` (removing and moving only soadwa's files) and
:mod:`~soadwa_cli.outputs.results_folder` (:class:`ResultsFolder`, which stages and places a folder).
"""

# re-exported for the modules of the package that import them from here
from soadwa_cli.outputs.contents import read_manifest, walk_files
from soadwa_cli.outputs.names import INTERNAL, MANIFEST
from soadwa_cli.outputs.results_folder import ResultsFolder

__all__ = ["INTERNAL", "MANIFEST", "ResultsFolder", "read_manifest", "walk_files"]
