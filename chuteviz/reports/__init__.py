"""Reports: the files an analysis leaves behind (CSV tables, PNG figures, report.md and
``.rrd`` recordings), with one table writer and one figure style."""
