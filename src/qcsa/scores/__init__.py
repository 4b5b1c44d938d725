"""Score matrices of a descriptor family and their files.

:mod:`qcsa.scores.compute` scores keyframes against their valid past (or another sequence) and builds the
files, :mod:`qcsa.scores.storage` is the file format (:class:`qcsa.scores.storage.ScoreFile`, dense or
"paths" storage), :mod:`qcsa.scores.retrieval` the top-M retrieval and its quality against the reference.

Nothing is imported here: importers name the submodule, so a job's code hash holds only the modules it uses.
"""
