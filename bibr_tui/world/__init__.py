"""The GridWorld: maps, the two-agent dynamics, episodes and metrics. No UI imports."""
