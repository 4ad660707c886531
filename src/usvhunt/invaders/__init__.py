"""The invader's motion: the built-in invader parts and the scenario's invader.

- :mod:`~usvhunt.invaders.motion`: constant, sinusoidal, sampled and evasive motion
  (``"harmonic"``, ``"sampled"``, ``"evasive"``) and :class:`~usvhunt.invaders.motion.Invader`;
- :mod:`~usvhunt.invaders.cover`: the evasive invader that seeks the lee of the nearest
  obstacle (``"cover"``);
- :mod:`~usvhunt.invaders.flight`: the flight course and autopilot gains those two share
  (no part of its own).

Every module of this package is imported when the built-ins are first asked for
(:func:`usvhunt.parts.builtin_names`); a new module here that registers a part is a new
built-in.
"""
