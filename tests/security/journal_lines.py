"""Reading a run journal's result lines in every format this gripfarm writes or reads
(docs/journal.md): format 5 holds runs [worker index, [entries]] naming `workers`; formats 3
and 4 one `worker` and its entries."""


def result_entries(line):
    """(worker, entry) for every result entry of a parsed result line, in journal order."""
    if "workers" not in line:
        return [(line["worker"], e) for e in line["results"]]
    return [(line["workers"][index], e) for index, entries in line["results"] for e in entries]


def entry_job_id(entry):
    return entry[0] if isinstance(entry, list) else entry["job_id"]


def results_by(lines, worker_suffix):
    """The result entries of every result line computed by a worker whose host:pid ends so."""
    return [e for l in lines if l.get("type") == "result"
            for w, e in result_entries(l) if w.endswith(worker_suffix)]
