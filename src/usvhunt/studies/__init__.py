"""Analyses that run the simulator, outside the kernel digest.

An edit here keeps every cached kernel: no module of this package is in the kernels' digest.

- :mod:`~usvhunt.studies.reproduce`: the paper's §4, three scenarios × two gain presets;
- :mod:`~usvhunt.studies.manoeuvre`: turning circle, zig-zag and speed step of a hull;
- :mod:`~usvhunt.studies.distributed`: the distributed law's communication limits, measured;
- :mod:`~usvhunt.studies.otter_lag`: the Otter's propeller lag against quasi-static thrust;
- :mod:`~usvhunt.studies.python_baseline`: the paper-constant loop in plain Python, the
  baseline of ``usvhunt speed``.
"""
