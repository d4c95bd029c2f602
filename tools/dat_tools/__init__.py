"""Python tools for the DAT firmware SIL: export, plot, inspect, gains."""
