"""Files: tables, output folders and files, figures, animation pages, the report, recordings."""
