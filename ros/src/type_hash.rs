//! REP-2011 type hashes (`RIHS01_…`): the SHA-256 of a type's description, its fields and
//! those of every type it refers to, written as JSON exactly as ROS 2's rosidl generator
//! writes it. Kilted announces them in discovery; a peer may compare them with its own.
//!
//! The descriptions come from `.msg` text ([`definitions`]), the fields of each ROS 2 type
//! the face uses. A field line is `TYPE NAME`; `TYPE` is a primitive, `pkg/Type`, with `[]`,
//! `[N]` or `[<=N]` after it for a sequence, an array or a bounded sequence, and `string<=N`
//! for a bounded string. Comments, constants (`TYPE NAME=VALUE`) and defaults do not count.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use sha2::{Digest, Sha256};

mod definitions;

/// What is wrong with a definition.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DefinitionError {
    #[error("no definition of `{0}`")]
    Unknown(String),
    #[error("`{type_name}`: line `{line}`: {why}")]
    BadLine {
        type_name: String,
        line: String,
        why: String,
    },
}

/// One field as REP-2011 describes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    pub name: String,
    pub type_id: u8,
    pub capacity: u64,
    pub string_capacity: u64,
    /// `pkg/msg/Type` for a nested type (alone or in an array), empty otherwise.
    pub nested: String,
}

/// REP-2011's numbers of the primitive types (`type_description_interfaces/FieldType`).
/// `char` is `uint8` and `byte` is `octet` in ROS 2's IDL, as rosidl translates them.
fn primitive_id(name: &str) -> Option<u8> {
    Some(match name {
        "int8" => 2,
        "uint8" | "char" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

const NESTED: u8 = 1;
const BOUNDED_STRING: u8 = 21;
/// Added to an element's id for an array, a bounded sequence, a sequence.
const ARRAY: u8 = 48;
const BOUNDED_SEQUENCE: u8 = 96;
const SEQUENCE: u8 = 144;

/// `pkg/Type` or `pkg/msg/Type` as `pkg/msg/Type`.
fn full_name(spec: &str) -> String {
    match spec.split('/').collect::<Vec<_>>()[..] {
        [package, name] => format!("{package}/msg/{name}"),
        _ => spec.to_string(),
    }
}

/// The field of the line `TYPE NAME` of a type of `package`, or `None` for a constant.
fn field(line: &str, package: &str) -> Result<Option<Field>, String> {
    let mut words = line.split_whitespace();
    let (Some(ty), Some(name)) = (words.next(), words.next()) else {
        return Err("needs a type and a name".into());
    };
    if name.contains('=') || words.clone().next().is_some_and(|w| w.starts_with('=')) {
        return Ok(None);
    }
    let (element, container, capacity) = match ty.split_once('[') {
        None => (ty, 0, 0),
        Some((element, rest)) => {
            let inner = rest.strip_suffix(']').ok_or("an array needs its `]`")?;
            match inner {
                "" => (element, SEQUENCE, 0),
                _ => {
                    let (kind, n) = match inner.strip_prefix("<=") {
                        Some(n) => (BOUNDED_SEQUENCE, n),
                        None => (ARRAY, inner),
                    };
                    let n = n.parse().map_err(|_| format!("`{inner}` is no size"))?;
                    (element, kind, n)
                }
            }
        }
    };
    let (id, string_capacity, nested) = match element.split_once("<=") {
        Some(("string", n)) => (
            BOUNDED_STRING,
            n.parse().map_err(|_| format!("`{n}` is no string size"))?,
            String::new(),
        ),
        Some(_) => return Err(format!("`{element}`: only a string takes `<=`")),
        None => match primitive_id(element) {
            Some(id) => (id, 0, String::new()),
            None if element.contains('/') => (NESTED, 0, full_name(element)),
            // A message of the same package, named without it.
            None if element.starts_with(|c: char| c.is_ascii_uppercase()) => {
                (NESTED, 0, format!("{package}/msg/{element}"))
            }
            None => {
                return Err(format!(
                    "`{element}` is no type; a nested one is `pkg/Type` (or `Type` of the same package)"
                ));
            }
        },
    };
    Ok(Some(Field {
        name: name.to_string(),
        type_id: id + container,
        capacity,
        string_capacity,
        nested,
    }))
}

/// The fields of `type_name` (`pkg/msg/Type`).
pub fn fields(type_name: &str) -> Result<Vec<Field>, DefinitionError> {
    let text =
        definitions::of(type_name).ok_or_else(|| DefinitionError::Unknown(type_name.into()))?;
    let package = type_name.split('/').next().unwrap_or_default();
    let mut fields = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let parsed = field(line, package).map_err(|why| DefinitionError::BadLine {
            type_name: type_name.into(),
            line: line.into(),
            why,
        })?;
        fields.extend(parsed);
    }
    if fields.is_empty() {
        // An empty structure gets one byte, as rosidl gives it.
        fields.push(Field {
            name: "structure_needs_at_least_one_member".into(),
            type_id: 3,
            capacity: 0,
            string_capacity: 0,
            nested: String::new(),
        });
    }
    Ok(fields)
}

/// `type_name` and every type it refers to, each once, by name.
fn closure(type_name: &str) -> Result<BTreeMap<String, Vec<Field>>, DefinitionError> {
    let mut all = BTreeMap::new();
    let mut todo = vec![type_name.to_string()];
    while let Some(name) = todo.pop() {
        if all.contains_key(&name) {
            continue;
        }
        let f = fields(&name)?;
        todo.extend(
            f.iter()
                .filter(|f| !f.nested.is_empty())
                .map(|f| f.nested.clone()),
        );
        all.insert(name, f);
    }
    Ok(all)
}

fn write_description(out: &mut String, name: &str, fields: &[Field]) {
    let _ = write!(out, "{{\"type_name\": \"{name}\", \"fields\": [");
    for (i, f) in fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let _ = write!(
            out,
            "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": \"{}\"}}}}",
            f.name, f.type_id, f.capacity, f.string_capacity, f.nested
        );
    }
    out.push_str("]}");
}

/// The JSON the hash is taken of: the type, then the types it refers to by name, as
/// Python's `json.dumps` writes them with `", "` and `": "` between items.
pub fn hashed_json(type_name: &str) -> Result<String, DefinitionError> {
    let all = closure(type_name)?;
    let mut out = String::from("{\"type_description\": ");
    write_description(&mut out, type_name, &all[type_name]);
    out.push_str(", \"referenced_type_descriptions\": [");
    let others: Vec<_> = all.iter().filter(|(name, _)| *name != type_name).collect();
    for (i, (name, fields)) in others.into_iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        write_description(&mut out, name, fields);
    }
    out.push_str("]}");
    Ok(out)
}

/// `RIHS01_` and the SHA-256 of [`hashed_json`] in hex.
pub fn type_hash(type_name: &str) -> Result<String, DefinitionError> {
    let digest = Sha256::digest(hashed_json(type_name)?.as_bytes());
    let mut hash = String::from("RIHS01_");
    for byte in digest {
        let _ = write!(hash, "{byte:02x}");
    }
    Ok(hash)
}

/// Every type the face sends or receives, with its hash.
pub fn face_types() -> Vec<(&'static str, String)> {
    definitions::FACE_TYPES
        .iter()
        .map(|&name| (name, type_hash(name).unwrap_or_else(|e| format!("({e})"))))
        .collect()
}

#[cfg(test)]
mod tests;
