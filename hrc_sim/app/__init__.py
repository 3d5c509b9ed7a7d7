"""The app: the commands on top of the simulation core, the env and the learners.

``train``, ``evaluate``, ``render``, ``sweep`` and ``baselines`` (each run as ``python -m
hrc_sim.<name>`` through a one-line door module), the learner glue (``pipeline``), the run
folder (``run``), a run's settings (``config``) and the VAE cache. Only the app imports
:mod:`agents`; nothing below it imports the app (docs/design.md, "Layers").
"""
