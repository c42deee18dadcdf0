"""Running one workflow job: the adapter's runner (``rulekit``: the job's configuration, its
log, provenance sidecars and MLflow run, one-line errors), the allocator's setting for it, and
its progress lines in the rule's log."""
