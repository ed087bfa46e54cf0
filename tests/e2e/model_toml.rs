//! model.toml: parsing, validation errors with key and line, and THEORY.md
//! section 7 item 7 (frame and unit invariance) through the files.
