//! Reading a recording back with rerun's decoder: its chunks by entity, whether an entity
//! has a component, an entity's poses over the executor's clock, and a series' sample times.

use std::collections::HashMap;
use std::io::BufReader;
use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use re_log_encoding::DecoderApp;
use rerun::components::{RotationQuat, Translation3D};
use rerun::log::{Chunk, LogMsg};
use rerun::{ComponentIdentifier, TimelineName};

pub const TIMELINE: &str = "executor_time";

/// Every chunk of the file, by entity path.
pub fn chunks_by_entity(path: &Path) -> HashMap<String, Vec<Chunk>> {
    let file = std::fs::File::open(path).expect("recording file");
    let mut by_entity: HashMap<String, Vec<Chunk>> = HashMap::new();
    for message in DecoderApp::decode_lazy(BufReader::new(file)) {
        if let LogMsg::ArrowMsg(_, arrow) = message.expect("decodable message") {
            let chunk = Chunk::from_arrow_msg(&arrow).expect("chunk");
            by_entity
                .entry(chunk.entity_path().to_string())
                .or_default()
                .push(chunk);
        }
    }
    by_entity
}

pub fn has_component(chunks: &HashMap<String, Vec<Chunk>>, entity: &str, component: &str) -> bool {
    chunks.get(entity).is_some_and(|list| {
        list.iter().any(|c| {
            c.component_descriptors()
                .any(|d| d.component.as_str() == component)
        })
    })
}

/// (executor time in ns, pose) of every transform logged at `entity` on the executor clock,
/// in time order.
pub fn poses(chunks: &HashMap<String, Vec<Chunk>>, entity: &str) -> Vec<(i64, Isometry3<f64>)> {
    let timeline = TimelineName::from(TIMELINE);
    let translation: ComponentIdentifier = rerun::Transform3D::descriptor_translation().component;
    let rotation: ComponentIdentifier = rerun::Transform3D::descriptor_quaternion().component;
    let mut out = Vec::new();
    for chunk in chunks.get(entity).into_iter().flatten() {
        if chunk.is_static() || !chunk.timelines().contains_key(&timeline) {
            continue;
        }
        let times = chunk.iter_component_indices(timeline, translation);
        let translations = chunk.iter_component::<Translation3D>(translation);
        let rotations = chunk.iter_component::<RotationQuat>(rotation);
        for (((time, _), t), q) in times.zip(translations).zip(rotations) {
            let [x, y, z] = t[0].0.0;
            let [qx, qy, qz, qw] = q[0].0.0;
            let pose = Isometry3::from_parts(
                Translation3::new(x.into(), y.into(), z.into()),
                UnitQuaternion::from_quaternion(Quaternion::new(
                    qw.into(),
                    qx.into(),
                    qy.into(),
                    qz.into(),
                )),
            );
            out.push((time.as_i64(), pose));
        }
    }
    out.sort_by_key(|(t, _)| *t);
    out
}

/// The times (raw: ns for the executor clock) of every row of `entity` on `timeline`,
/// sorted.
pub fn sample_times(
    chunks: &HashMap<String, Vec<Chunk>>,
    entity: &str,
    timeline: &'static str,
) -> Vec<i64> {
    let timeline = TimelineName::from(timeline);
    let mut times: Vec<i64> = chunks
        .get(entity)
        .into_iter()
        .flatten()
        .filter_map(|c| c.timelines().get(&timeline))
        .flat_map(|column| column.times_raw().iter().copied())
        .collect();
    times.sort_unstable();
    times
}
