"""Batch experiments: many independent episodes on local processes or a Ray cluster.

:mod:`explore.app.batch.executor` runs episodes (``fn(**kwargs)``) resumably with retries;
:mod:`explore.app.batch.sweep` expands a sweep file (``kind: sweep``) into episodes;
:mod:`explore.app.batch.aggregate` turns the episode records into one table and a summary.
"""
from explore.app.batch.executor import Episode, EpisodeRecord, read_episode_records, run_episodes

__all__ = ["Episode", "EpisodeRecord", "run_episodes", "read_episode_records"]
