"""What ties the phases into one pipeline: the whole config, one validated section per phase."""
