"""Diagnose every flight log of a folder with Dask distributed, one `rotormix.diagnose` per task.

    python python/examples/dask_fleet.py LOGS_DIR [SCHEDULER_ADDRESS]

Without an address it starts a LocalCluster of two worker processes on this machine. On a real
cluster, start `dask scheduler` on one machine and `dask worker tcp://SCHEDULER:8786` on each of the
others (each with `pip install rotormix` and the logs reachable at the same path, e.g. on a shared
file system), then pass tcp://SCHEDULER:8786: the same code runs there.
"""

import pathlib
import sys

from dask.distributed import Client, LocalCluster

import rotormix


def diagnose_one(path):
    """One flight's summary row; a log rotormix refuses becomes an error row, never a failed batch."""
    try:
        report = rotormix.diagnose(path)
    except ValueError as e:
        return {"flight": str(path), "verdict": "error", "findings": [], "error": str(e)}
    return {
        "flight": str(path),
        "verdict": report["verdict"],
        "findings": [f["effect"] for f in report["findings"]],
        "error": None,
    }


def diagnose_folder(client, folder):
    """Maps `diagnose_one` over every `.ulg` below `folder` on the client's cluster, in file order."""
    paths = sorted(str(p) for p in pathlib.Path(folder).rglob("*.ulg"))
    return client.gather(client.map(diagnose_one, paths))


def main():
    folder = sys.argv[1]
    if len(sys.argv) > 2:
        client = Client(sys.argv[2])
    else:
        client = Client(LocalCluster(n_workers=2, threads_per_worker=1, processes=True))
    with client:
        for row in diagnose_folder(client, folder):
            print(row["flight"], row["verdict"], ", ".join(row["findings"]), row["error"] or "")


if __name__ == "__main__":
    main()
