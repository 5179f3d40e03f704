"""
Post-analysis of runs, in the paper's terms: series, summaries, figures, reports, tables.

Imports the model and the configuration, never ROS; matplotlib only in ``figures``
(and what imports it), when a figure is drawn.
"""
