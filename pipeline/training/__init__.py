"""Training one classifier variant: its config, the data module, the Lightning module and the run."""
