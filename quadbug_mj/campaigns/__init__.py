"""Campaigns: many flights over generated and given maps, scored against the truth.

Interface:

* :class:`CampaignSpec` / :func:`campaign_from_options` (:mod:`.grid`): maps x
  seeds x planners x every swept option (:data:`AXES`);
* :func:`run_campaign` (:mod:`.execute`) on a :class:`LocalPool` or a
  :class:`DaskCluster`: writes ``runs.csv``, ``maps.csv``, ``maps/``; resumes;
* :func:`write_summary`, :func:`write_plots` (:mod:`.summary`): ``summary.md``
  and the figures, from the rows alone.
"""

from quadbug_mj.campaigns.execute import (CampaignResult, DaskCluster, LocalPool, error_row, fly_flight,
    make_map, run_campaign)
from quadbug_mj.campaigns.grid import (AXES, Axis, CampaignSpec, FlightSpec, MapSource,
    campaign_from_options, load_campaign_file, parse_seeds)
from quadbug_mj.campaigns.store import CsvStore, read_rows, run_columns
from quadbug_mj.campaigns.summary import group_stats, wilson_interval, write_plots, write_summary

__all__ = ["AXES", "Axis", "CampaignSpec", "FlightSpec", "MapSource", "campaign_from_options",
           "load_campaign_file", "parse_seeds", "run_campaign", "LocalPool", "DaskCluster",
           "CampaignResult", "fly_flight", "make_map", "error_row", "CsvStore", "read_rows",
           "run_columns", "write_summary", "write_plots", "group_stats", "wilson_interval"]
