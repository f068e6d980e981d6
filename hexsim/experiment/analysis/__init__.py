"""The numbers a run is judged by: the metrics, defined once for every condition
(:mod:`.metrics`), and the paper's measured numbers to compare with (:mod:`.paper`)."""
