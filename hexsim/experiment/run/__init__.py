"""Running the experiment: one closed-loop episode (:mod:`.runner`), what a run returns
(:mod:`.rows`), the paper's protocol in parallel processes (:mod:`.protocol`), the
randomised protocol (:mod:`.randomised`) and the unstabilised event's severity on a robot
(:mod:`.severity`, ``hexcache experiment --severity``)."""
