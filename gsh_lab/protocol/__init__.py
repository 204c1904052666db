"""Protocol stage of the pipeline: YAML text -> validated, typed objects (:mod:`.schema`)."""
