"""Run files (TOML) of the demo and the paper's study, extra graphs, and long study scripts."""
