"""Files: the only layer that knows file and folder names.

- ``layout``: where every output goes;
- ``tables``: CSV and JSON text;
- ``atomic``: atomic files and staged output folders;
- ``plots``, ``sweep_plots``: the figures;
- ``animation``: the meshcat scene and offline animation pages;
- ``report``: ``report.md`` and the docs' tables, rendered from JSON documents;
- ``writers``: results into files.
"""
