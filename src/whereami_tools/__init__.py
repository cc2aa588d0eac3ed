"""whereami_tools: the project's Python, in one place - planar poses and error metrics
(metrics), statistics (stats), the results table (results), trial orchestration (trial,
experiment) and the report (report). Everything but `trial` runs without ROS."""
