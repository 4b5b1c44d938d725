"""Global LiDAR descriptors: one module per family behind a common interface.

Families: ``scan_context_pp``, ``lidar_iris``, ``ndt_map_code``, ``ring_pp``; shared FFT
shift correlation in ``correlation``. ``qcsa.descriptors.registry`` resolves
config entries (built-in names and ``"package.module:Class"``); it is not
imported here, so importing the interface does not load every family.
"""

from qcsa.descriptors.base import Descriptor

__all__ = ["Descriptor"]
