"""The learners of the pipeline (the package the flat learner modules move into, issue 23)."""
