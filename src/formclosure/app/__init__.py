"""What users run: the ``formclosure`` command (``cli``), one part file solved into its JSON
document (``document``), libraries of parts on Dask (``batch``), HTML reports (``report``)
and matplotlib pictures (``plot``)."""
