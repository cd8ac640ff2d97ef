//! Thrust-stand import (being written).
