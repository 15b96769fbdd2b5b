//! Examples of motorskill used as a library; each example is one file beside this one.
