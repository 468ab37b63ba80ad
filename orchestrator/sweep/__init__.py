"""Sweeps: many runs of the car (vehicle variants x cycles x schedules x FMUs) as Dask tasks, resumable.

``load_sweep`` reads the sweep file (``file``), ``plan_sweep`` resolves each run and its key
(``plan``, ``keys``), ``run_sweep`` runs them on a Dask cluster (``run``, one run per task:
``task``) into ``DIR/runs.parquet`` (``table``); ``plot_sweep`` draws the study's figures (``plots``).
"""
