"""Plumbing shared by every layer: atomic writes, command-line helpers, the GL backend, the
allocator settings of long runs and the guard against an unstable simulation."""
