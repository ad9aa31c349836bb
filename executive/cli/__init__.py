"""The `polar` command line: the composition root that builds the concrete world."""
