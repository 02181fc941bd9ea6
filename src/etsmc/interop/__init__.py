"""Adapters to other ecosystems, each an optional extra (``docs/online.md``):

- :mod:`etsmc.interop.control`: the controller (with its observer and hold) and the plant as
  python-control ``nlsys`` systems (``pip install 'etsmc[control]'``);
- :mod:`etsmc.interop.gym`: the Gymnasium environment ``etsmc/Tracking-v0`` and the article's
  controller as a policy (``pip install 'etsmc[gym]'``).

Both drive the engine's kernels through :class:`etsmc.online.Tracker` and the plant kernels;
neither holds an equation of its own.
"""
