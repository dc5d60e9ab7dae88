"""Results I/O: the folder layout, where results go, the files' integrity, the tables.

- :mod:`.layout`: table names, partitions and the folder errors;
- :mod:`.storage`: a folder or an fsspec URL, staging and publishing a run;
- :mod:`.integrity`: what each run wrote (sizes, SHA-256) and the checks on it;
- :mod:`.tables`: the tables' schemas, writers, readers and the runs' fingerprints.
"""
