"""advdex-tables: the paper's tables and figures from simulated data, stage by stage (docs/tables.md)."""
