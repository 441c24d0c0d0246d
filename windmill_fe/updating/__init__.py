"""FE model updating against measured FRFs: import, modal extraction, correlation, updating."""
