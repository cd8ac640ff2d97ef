//! Reading recordings from CSV (spec section 1). (Being written.)
