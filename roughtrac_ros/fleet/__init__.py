"""Fleet archives: ``roughtrac batch`` replays every bag of some folders into one Parquet dataset
(one row per window, a summary row per bag, a failures table), on a Dask cluster; and the fleet
report of such a dataset. ROS-free, like the offline replay it runs.

* rows.py     one bag's replay as table rows (windows, summary)
* dataset.py  the dataset on disk: schema, per-bag atomic files, what is done, reading it back
* batch.py    finding bags, the Dask job, retries, skipping, progress, stopping
* worker.py   what each worker process of the local cluster starts with
* report.py   the fleet's HTML page
"""
