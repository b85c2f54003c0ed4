"""sim_bus package."""
