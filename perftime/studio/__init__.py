"""The interactive studio: perform over the motion path, see and fix the match, preview, save.

:mod:`perftime.studio.session` holds the state (no window), :mod:`.app` the
pygame window, :mod:`.draw` its drawing, :mod:`.inputs` the take sources,
:mod:`.tour` a scripted headless session that drives the window like a user
(used by the tests and ``perftime studio --screenshot DIR``).
"""
