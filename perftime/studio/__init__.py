"""The interactive studio: perform over the motion path, see and fix the match, tap the keys, preview, save.

:mod:`perftime.studio.session` holds the state (no window); :mod:`.app` is the
pygame window loop, composed of rooms: :mod:`.commands` (what the keys do), :mod:`.perform`
(takes), :mod:`.pointer` (the mouse), :mod:`.tapmode` (tap timing); :mod:`.keymap` is the one key table
(dispatch, help, docs), :mod:`.draw` the renderer given a
:class:`~perftime.studio.draw.Picture`, :mod:`.theme` its look, :mod:`.layout`
the window's areas, :mod:`.modes` the modes; :mod:`.inputs` the take sources;
:mod:`.tour` a scripted headless session that drives the window like a user
(used by the tests and ``perftime studio --screenshot DIR``).
"""
