"""Analysis of a results folder: envelopes, extreme values and crossing statistics."""
