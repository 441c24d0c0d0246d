"""Post-processing of results: whirl signals (:mod:`.signals`: spectra, revolutions, waterfalls,
peaks, sidebands) and force phasors (:mod:`.force_balance`)."""
