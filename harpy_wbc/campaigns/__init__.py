"""Campaigns: many closed-loop runs of one scenario over grids, random draws and seeds, on Dask, as a table.

:class:`~harpy_wbc.campaigns.spec.Campaign` says what runs (from ``harpy-wbc sweep`` options or a TOML file under
``campaigns/``); :func:`~harpy_wbc.campaigns.execute.execute` runs what the table lacks;
:func:`~harpy_wbc.campaigns.report.report` summarizes it.
"""

from harpy_wbc.campaigns.spec import Campaign, RunSpec, run_key

__all__ = ["Campaign", "RunSpec", "run_key"]
