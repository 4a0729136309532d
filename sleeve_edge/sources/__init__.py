"""Where samples come from: the simulated BioSleeve, recorded datasets, MCAP recordings."""
