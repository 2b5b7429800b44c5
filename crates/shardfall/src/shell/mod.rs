//! Shell mode (placeholder).
