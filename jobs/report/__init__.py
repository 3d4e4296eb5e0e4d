"""The browser report: a static, offline site of a results folder (``wtsj report``).

:mod:`jobs.report.catalog` reads what the site shows through the public readers of
:mod:`jobs.results`, :mod:`jobs.report.library_map` orders the library map,
:mod:`jobs.report.featured` makes the pictures and players of the pairs shown in full, and
:mod:`jobs.report.site` writes the pages from the Jinja2 templates beside it.
"""
