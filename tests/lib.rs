//! End-to-end checks of motorskill that span crates; the checks are its integration tests.
