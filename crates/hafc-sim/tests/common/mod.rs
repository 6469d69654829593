//! What several test files share: the identification of the testbeds they
//! run, once per test binary.
#![allow(dead_code)]

use hafc_sim::setup::MapCache;
use hafc_sim::testbed::FrictionMap;
use hafc_sim::Testbed;

/// The identifications of the testbeds this binary's tests run.
pub static MAPS: MapCache = MapCache::new();

/// The friction map identified on `tb`, once per testbed.
pub fn map(tb: &Testbed) -> FrictionMap {
    MAPS.get(tb).expect("the testbed identifies")
}
