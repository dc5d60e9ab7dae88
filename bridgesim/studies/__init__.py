"""Studies: one realisation as named steps, and many of them on a pool or a Dask cluster.

- :mod:`.realisation`: the pipeline (plan, build, integrate, result);
  :mod:`.inputs`, :mod:`.recorders`, :mod:`.traffic_sources`: its parts;
  :mod:`.memory`: the memory a run will need; :mod:`.progress`: progress lines;
- :mod:`.study`: many realisations, resumable; :mod:`.distributed`: on Dask;
- :mod:`.attribution`: WT - (W+T) split by mechanism; :mod:`.worst_case`: the worst
  combination of case and traffic state.
"""
