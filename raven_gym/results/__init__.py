"""The result tables of the README: the paper's Table I (:mod:`~raven_gym.results.table1`,
written by :mod:`~raven_gym.results.table1_report`) and Table II with the transfer table under
the robust profile (:mod:`~raven_gym.results.table2`, :mod:`~raven_gym.results.table2_report`).

The top layer of the package: the pipelines run the methods of :mod:`raven_gym.evaluation` as
picklable jobs in a process pool (:mod:`~raven_gym.results.jobs`), select the tuned baselines
and check the goals (:mod:`~raven_gym.results.goals`); the reports write JSON, Markdown and the
figures of :mod:`raven_gym.viz`. ``docs/make_results.py`` is their command line.
"""
