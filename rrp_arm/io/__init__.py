"""Files: the only layer that knows file and folder names.

- ``layout``: where every output goes;
- ``tables``: CSV and JSON text;
- ``output``, ``output_file``: output folders (locked, staged, owned file by file) and files;
- ``plots``, ``sweep_plots``, ``identify_plots``: the figures;
- ``recorded``: reading a recording for identification;
- ``animation``: the meshcat scene and offline animation pages;
- ``report``: ``report.md`` and the docs' tables, rendered from JSON documents;
- ``writers``: results into files.
"""
