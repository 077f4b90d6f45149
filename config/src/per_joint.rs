//! A value the cell file gives once for all six joints or once per joint.

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

/// One value per joint J1 … J6. In the cell file either one number (every joint the
/// same) or an array of six.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerJoint(pub [f64; 6]);

impl PerJoint {
    /// The same value for every joint.
    pub const fn all(value: f64) -> Self {
        Self([value; 6])
    }

    pub fn get(&self, joint: usize) -> f64 {
        self.0[joint]
    }

    pub fn max(&self) -> f64 {
        self.0.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
}

impl Serialize for PerJoint {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.iter().all(|v| *v == self.0[0]) {
            s.serialize_f64(self.0[0])
        } else {
            self.0.serialize(s)
        }
    }
}

struct PerJointVisitor;

impl<'de> Visitor<'de> for PerJointVisitor {
    type Value = PerJoint;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("one number for every joint, or an array of six (J1 … J6)")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<PerJoint, E> {
        Ok(PerJoint::all(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<PerJoint, E> {
        Ok(PerJoint::all(v as f64))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<PerJoint, E> {
        Ok(PerJoint::all(v as f64))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<PerJoint, A::Error> {
        let mut values = [0.0; 6];
        let mut n = 0;
        while let Some(v) = seq.next_element::<f64>()? {
            if n < 6 {
                values[n] = v;
            }
            n += 1;
        }
        if n != 6 {
            return Err(de::Error::custom(format!(
                "an array of {n} numbers; give one number for every joint, or six (J1 … J6)"
            )));
        }
        Ok(PerJoint(values))
    }
}

impl<'de> Deserialize<'de> for PerJoint {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<PerJoint, D::Error> {
        d.deserialize_any(PerJointVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize, Serialize)]
    struct Holder {
        v: PerJoint,
    }

    #[test]
    fn one_number_or_six_and_nothing_else() {
        let one: Holder = toml::from_str("v = 0.5").unwrap();
        assert_eq!(one.v, PerJoint::all(0.5));
        let int: Holder = toml::from_str("v = 1").unwrap();
        assert_eq!(int.v, PerJoint::all(1.0));
        let six: Holder = toml::from_str("v = [1, 2, 3, 4, 5, 6.5]").unwrap();
        assert_eq!(six.v.0, [1.0, 2.0, 3.0, 4.0, 5.0, 6.5]);
        assert_eq!(six.v.max(), 6.5);
        let five = toml::from_str::<Holder>("v = [1, 2, 3, 4, 5]")
            .err()
            .unwrap();
        assert!(five.to_string().contains("an array of 5 numbers"), "{five}");
        let text = toml::from_str::<Holder>("v = \"x\"").err().unwrap();
        assert!(text.to_string().contains("or an array of six"), "{text}");
        // Written back as it would be read.
        assert_eq!(toml::to_string(&one).unwrap().trim(), "v = 0.5");
        let back: Holder = toml::from_str(&toml::to_string(&six).unwrap()).unwrap();
        assert_eq!(back.v, six.v);
    }
}
