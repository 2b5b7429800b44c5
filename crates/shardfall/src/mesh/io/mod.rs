//! File I/O (stub).
