"""Workspace tooling: YAML launch-file runner and MCAP bag recorder/player."""
