"""Robot descriptions (TOML) of the climbing robot; later also the simulated controller side."""
