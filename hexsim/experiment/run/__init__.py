"""Running the experiment: one closed-loop episode (:mod:`.runner`), what a run returns
(:mod:`.rows`), the paper's protocol in parallel processes (:mod:`.protocol`) and the
randomised protocol (:mod:`.randomised`)."""
