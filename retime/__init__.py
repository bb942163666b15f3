"""retime: the pure numeric core of perftime.

Curves and scenes (:mod:`retime.curves`, :mod:`retime.scene`), views
(:mod:`retime.camera`), motion and timing paths (:mod:`retime.paths`),
features and correspondence (:mod:`retime.features`,
:mod:`retime.correspondence`), time warps (:mod:`retime.warp`), retiming
(:mod:`retime.retime`).  Reading and writing scene files lives beside the
core, in :mod:`scenefiles`.

numpy and scipy in, new objects out: nothing here imports a device, OpenCV
or pygame.
"""
