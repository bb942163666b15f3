"""retime: the pure numeric core of perftime.

Curves and scenes (:mod:`retime.curves`, :mod:`retime.scene`), views
(:mod:`retime.camera`), motion and timing paths (:mod:`retime.paths`), a
take as the core receives it (:mod:`retime.performance`: ``Performance``,
``PerformedAgainst`` and ``timing_path``), features and correspondence
(:mod:`retime.features`, :mod:`retime.correspondence` with the method
table, :mod:`retime.pairs`, :mod:`retime.take3d`), anchors
(:mod:`retime.anchors`, :mod:`retime.follow`), time values
(:mod:`retime.warp`: ``TimeWarp``, ``TimeRange``), retiming
(:mod:`retime.retime`, :mod:`retime.partial`, :mod:`retime.editing`),
optional numba (:mod:`retime.jit`).  Reading and writing scene files lives
beside the core, in :mod:`scenefiles`.

numpy and scipy in, new objects out: nothing here imports a device, OpenCV
or pygame (``tests/test_architecture.py`` checks it).
"""
