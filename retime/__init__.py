"""retime: the pure numeric core of perftime.

Curves and scenes (:mod:`retime.curves`, :mod:`retime.scene`), views
(:mod:`retime.camera`), motion and timing paths (:mod:`retime.paths`),
features and correspondence (:mod:`retime.features`,
:mod:`retime.correspondence`), time warps (:mod:`retime.warp`), retiming
(:mod:`retime.retime`) and scene files (:mod:`retime.formats`,
:mod:`retime.gltf`, :mod:`retime.native`).

numpy and scipy in, new objects out: nothing here imports a device, OpenCV
or pygame.
"""
