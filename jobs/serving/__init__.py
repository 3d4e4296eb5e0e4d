"""Serving the results: Table II queries of library sequences and the online index of new recordings."""
