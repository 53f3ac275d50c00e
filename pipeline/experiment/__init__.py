"""An experiment declared in one file (datasets, trainings, tables) and its run on Ray."""
