"""Files: the only layer that knows file and folder names (:mod:`rrp_arm.io.layout`).

Tables, output folders and files, figures, animation pages, the report, and reading recordings.
"""
