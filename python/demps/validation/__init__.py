"""Validation cases: each runs a shipped case, measures it against an
analytic solution or experiment, and draws the figures of docs/."""
