"""The report: verdicts, tables and figures from the stages' metrics and episodes."""
