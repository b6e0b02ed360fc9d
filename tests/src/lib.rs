//! End-to-end tests across both programs live in `tests/tests/`; this crate only hosts them.
