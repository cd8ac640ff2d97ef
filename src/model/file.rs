//! Reading and writing vehicle model TOML files (spec section 2). (Being written.)
