"""The standard sequence format, its readers (simulated and real data) and motion-based keyframe selection.

Nothing is re-exported here, so a job's code hash (``qcsa.provenance``) covers
only the modules it uses; import from the submodules:

* ``qcsa.io.sequence``: the keyframe table and :func:`~qcsa.io.sequence.load_sequence`
* ``qcsa.io.scans``: scan storage (range images, point clouds)
* ``qcsa.io.keyframes``: keyframe selection on odometry
* ``qcsa.io.files``, ``qcsa.io.errors``, ``qcsa.io.atomic``: reading and writing pipeline files, format errors
* ``qcsa.io.reader``, ``qcsa.io.stream``, ``qcsa.io.trajectory``: the reader interface, stamped scan streams,
  pose files
* ``qcsa.io.kitti``, ``qcsa.io.mulran``, ``qcsa.io.helipr``, ``qcsa.io.rosbag``: the real-data readers,
  found by ``source.kind`` in ``qcsa.io.registry``; ``qcsa.io.sources``: the source section's helpers
"""
