"""Readers turn one input (a file or a data set directory) into source episodes in an embodiment's native form."""
