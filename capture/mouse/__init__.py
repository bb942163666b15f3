"""``mouse:`` — pointer samples from a pygame window.

- :mod:`capture.mouse.device` — the ``mouse:`` device (the pygame event queue, SDL tick mapping).

Its simulator is a stream of pygame events handed to
:meth:`capture.mouse.device.MouseDevice.feed` (the study's ``mouse-sim``).
"""
