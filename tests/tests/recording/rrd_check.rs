//! Whether a recording is one the viewer reads as written: every rerun column of its
//! declared type, and a footer that indexes every chunk at its offset.

use std::collections::{HashMap, HashSet};
use std::io::BufReader;
use std::path::Path;
use std::task::{Context, Poll, Waker};

use re_log_encoding::{DecodeError, DecoderApp, RawRrdManifest, RrdManifest};
use rerun::StoreId;
use rerun::external::arrow::array::Array as _;
use rerun::external::re_sdk_types::reflection::{
    ComponentDescriptorExt as _, Reflection, generate_reflection,
};
use rerun::log::{Chunk, ChunkId, LogMsg};

/// What would keep rerun's viewer from reading the recording at `path` as written, one
/// line each: a message that does not decode; a rerun component column whose rows are not
/// that component's Arrow type, or that is deprecated or unknown to this rerun version; a
/// column filed under an archetype field that this version gives another component type; a
/// file without a footer, or a footer whose manifest does not list exactly the chunks of
/// the stream, each readable at the offset it gives. Empty when the file is sound.
pub fn recording_problems(path: &Path) -> Vec<String> {
    let reflection = generate_reflection().expect("rerun's reflection");
    let mut problems = Vec::new();
    let open = || std::fs::File::open(path).expect("recording file");
    let mut streamed: HashMap<_, HashSet<_>> = HashMap::new();
    let mut messages = DecoderApp::decode_lazy(BufReader::new(open()));
    for message in messages.by_ref() {
        let (store, arrow) = match message {
            Ok(LogMsg::ArrowMsg(store, arrow)) => (store, arrow),
            Ok(_) => continue,
            Err(error) => {
                problems.push(format!("undecodable message: {error}"));
                break;
            }
        };
        let chunk = match Chunk::from_arrow_msg(&arrow) {
            Ok(chunk) => chunk,
            Err(error) => {
                problems.push(format!("a message that is not a chunk: {error}"));
                continue;
            }
        };
        streamed.entry(store).or_default().insert(chunk.id());
        column_problems(&chunk, &reflection, &mut problems);
    }
    problems.extend(footer_problems(path, messages.rrd_manifests(), &streamed));
    problems
}

/// What is wrong with the footer: missing, corrupt, listing other chunks than the stream
/// holds, or pointing at offsets where they are not.
fn footer_problems(
    path: &Path,
    manifests: Result<Vec<RawRrdManifest>, DecodeError>,
    streamed: &HashMap<StoreId, HashSet<ChunkId>>,
) -> Vec<String> {
    let mut problems = Vec::new();
    let manifests = match manifests {
        Ok(manifests) => manifests,
        Err(error) => return vec![format!("corrupt footer: {error}")],
    };
    if manifests.is_empty() {
        problems.push("no footer (the writer did not finish the file)".to_owned());
    }
    let file = std::fs::File::open(path).expect("recording file");
    for raw in &manifests {
        let store = raw.store_id.recording_id().to_string();
        let manifest = match RrdManifest::try_new(raw) {
            Ok(manifest) => manifest,
            Err(error) => {
                problems.push(format!("recording {store}: unreadable manifest: {error}"));
                continue;
            }
        };
        let listed: HashSet<_> = manifest.col_chunk_ids().iter().copied().collect();
        if streamed.get(&raw.store_id) != Some(&listed) {
            problems.push(format!(
                "recording {store}: the footer lists {} chunks, the stream holds {}",
                listed.len(),
                streamed.get(&raw.store_id).map_or(0, HashSet::len)
            ));
        }
        let read = already_ready(re_log_encoding::read_chunks(
            &file,
            &manifest,
            manifest.col_chunk_ids(),
        ));
        match read {
            Ok(chunks) if chunks.iter().map(|c| c.id()).collect::<HashSet<_>>() == listed => {}
            Ok(_) => problems.push(format!(
                "recording {store}: the chunks at the footer's offsets are not the ones it names"
            )),
            Err(error) => problems.push(format!(
                "recording {store}: a chunk is unreadable at the footer's offset: {error}"
            )),
        }
    }
    problems
}

/// What is wrong with `chunk`'s rerun columns: a component rerun does not know or has
/// deprecated, rows not of their declared type, an archetype field that is not there.
fn column_problems(chunk: &Chunk, reflection: &Reflection, problems: &mut Vec<String>) {
    for column in chunk.components().0.values() {
        let descriptor = &column.descriptor;
        let Some(component_type) = descriptor.component_type else {
            continue;
        };
        if !component_type.full_name().starts_with("rerun.") {
            continue;
        }
        let at = format!("{}:{}", chunk.entity_path(), descriptor.component);
        let Some(known) = reflection.components.get(&component_type) else {
            problems.push(format!("{at}: {component_type} is unknown to rerun 0.36.3"));
            continue;
        };
        if let Some(notice) = known.deprecation_summary {
            problems.push(format!("{at}: {component_type} is deprecated ({notice})"));
        }
        let list = &column.list_array;
        if let Some(error) = (0..list.len())
            .filter(|&row| list.is_valid(row))
            .find_map(|row| (known.verify_arrow_array)(list.value(row).as_ref()).err())
        {
            problems.push(format!("{at}: rows are not {component_type}: {error}"));
        }
        let Some(archetype) = descriptor.archetype else {
            continue;
        };
        if !archetype.full_name().starts_with("rerun.") {
            continue;
        }
        let field = reflection
            .archetypes
            .get(&archetype)
            .and_then(|a| a.field_by_name(descriptor.archetype_field_name()));
        match field {
            None => problems.push(format!("{at}: {archetype} has no such field")),
            Some(field) if field.component_type != component_type => problems.push(format!(
                "{at}: {archetype} holds {} there, not {component_type}",
                field.component_type
            )),
            Some(_) => {}
        }
    }
}

/// The output of a future that never waits: rerun's reader of a local file reads in place.
fn already_ready<F: Future>(future: F) -> F::Output {
    let mut future = std::pin::pin!(future);
    match future
        .as_mut()
        .poll(&mut Context::from_waker(Waker::noop()))
    {
        Poll::Ready(output) => output,
        Poll::Pending => panic!("reading a local file waited on something"),
    }
}
