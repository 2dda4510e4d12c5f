"""The paper's six-arm comparison (Fig. 5): ``arms`` (what is compared, and the paper's numbers), ``run``
(queue and execute every arm × trial, resumable), ``report`` (table, tests, figures) and ``probe`` (the
arbitrator probe of the v1 report)."""
