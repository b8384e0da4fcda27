//! The crate's one error type.

use std::path::PathBuf;

/// Which item of a recording a CRC protects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrcSection {
    /// One chunk (its uncompressed records).
    Chunk,
    /// The whole data section.
    DataSection,
    /// The summary section.
    Summary,
}

impl std::fmt::Display for CrcSection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CrcSection::Chunk => "chunk",
            CrcSection::DataSection => "data section",
            CrcSection::Summary => "summary section",
        })
    }
}

/// Everything that can go wrong while reading a manifest or a recording.
///
/// Every variant names the file, and where it applies the TOML key path, the MCAP topic, the
/// channel, the sample index or the table row.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The file could not be opened, read or written.
    #[error("{}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },

    // ----- manifests -----
    /// The manifest is not valid TOML.
    #[error("{}: invalid TOML: {message}", file.display())]
    Toml {
        /// The manifest.
        file: PathBuf,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A key that the schema does not define.
    #[error(
        "{}: {}: unknown key `{key}`{}; valid keys are {}",
        file.display(),
        if table.is_empty() { "(top level)" } else { table },
        suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default(),
        quote_list(valid)
    )]
    UnknownKey {
        /// The manifest.
        file: PathBuf,
        /// The path of the table holding the key (empty for the top level).
        table: String,
        /// The unknown key.
        key: String,
        /// The keys valid in that table.
        valid: Vec<String>,
        /// The closest valid key, when one is close enough to be a typo.
        suggestion: Option<String>,
    },
    /// A required key is absent.
    #[error("{}: {path}: missing required key{}", file.display(), hint.as_ref().map(|h| format!(" ({h})")).unwrap_or_default())]
    MissingKey {
        /// The manifest.
        file: PathBuf,
        /// The full path of the missing key.
        path: String,
        /// What would satisfy the rule, when there is a choice.
        hint: Option<String>,
    },
    /// A value of the wrong type or outside its allowed range.
    #[error("{}: {path}: expected {expected}, got {got}", file.display())]
    InvalidValue {
        /// The manifest.
        file: PathBuf,
        /// The full path of the value.
        path: String,
        /// What the schema allows.
        expected: String,
        /// What the file holds.
        got: String,
    },
    /// A name that must be unique appears twice.
    #[error("{}: {path}: duplicate name `{name}` (first used at {first})", file.display())]
    DuplicateName {
        /// The manifest.
        file: PathBuf,
        /// The path of the second occurrence.
        path: String,
        /// The repeated name.
        name: String,
        /// The path of the first occurrence.
        first: String,
    },
    /// A reference to a body, dof or material that does not exist.
    #[error("{}: {path}: `{name}` is not a known {what}; known: {}", file.display(), quote_list(known))]
    Unresolved {
        /// The manifest.
        file: PathBuf,
        /// The path of the reference.
        path: String,
        /// The name that does not resolve.
        name: String,
        /// What kind of thing it should name ("model body", "material", ...).
        what: &'static str,
        /// The names that would resolve.
        known: Vec<String>,
    },
    /// The model a manifest defines cannot be built (or its matrices are invalid).
    #[error("{}: {path}: {source}", file.display())]
    Model {
        /// The manifest.
        file: PathBuf,
        /// The key path of the model part (`model`, `model.mass_matrix`, ...).
        path: String,
        /// What the model code found.
        #[source]
        source: identify::Error,
    },
    /// A command that needs the nominal model was given a model-free experiment.
    #[error("{}: {what} needs a nominal model: add a [model] table (see docs/formats/experiment.md)", file.display())]
    NoModel {
        /// The manifest.
        file: PathBuf,
        /// What needs the model, e.g. "`ident predict`".
        what: String,
    },
    /// Runs are declared but there is not exactly one input channel.
    #[error("{}: channel: expected exactly one channel with role = \"input\", found {found}{}", file.display(), if names.is_empty() { String::new() } else { format!(" ({})", quote_list(names)) })]
    InputChannelCount {
        /// The manifest.
        file: PathBuf,
        /// How many input channels there are.
        found: usize,
        /// Their names.
        names: Vec<String>,
    },
    /// A run's recording file does not exist.
    #[error("{}: {path}: recording not found at {}", file.display(), resolved.display())]
    RunFileMissing {
        /// The manifest.
        file: PathBuf,
        /// `run[i].file`.
        path: String,
        /// The path it resolves to, relative to the experiment directory.
        resolved: PathBuf,
    },

    // ----- recordings -----
    /// The file extension is not one of `.mcap`, `.csv`, `.parquet`.
    #[error("{}: unsupported recording format (expected .mcap, .csv or .parquet)", file.display())]
    UnsupportedFormat {
        /// The file.
        file: PathBuf,
    },
    /// The file does not start (or end) with the MCAP magic bytes.
    #[error("{}: bad magic: not an MCAP file", file.display())]
    BadMagic {
        /// The file.
        file: PathBuf,
    },
    /// The file ends in the middle of a record or lacks its footer.
    #[error("{}: truncated: the file ends in the middle of a record{}", file.display(), after.map(|n| format!(" (after sample index {n})")).unwrap_or_default())]
    Truncated {
        /// The file.
        file: PathBuf,
        /// The last sample index read before the truncation, if any.
        after: Option<u64>,
    },
    /// A stored CRC does not match the data.
    #[error("{}: {section} CRC mismatch: stored {expected:08x}, computed {got:08x}", file.display())]
    CrcMismatch {
        /// The file.
        file: PathBuf,
        /// What the CRC covers.
        section: CrcSection,
        /// The CRC stored in the file.
        expected: u32,
        /// The CRC of the bytes read.
        got: u32,
    },
    /// Any other structural MCAP problem reported by the MCAP parser.
    #[error("{}: invalid MCAP: {source}", file.display())]
    Mcap {
        /// The file.
        file: PathBuf,
        /// The parser's error.
        #[source]
        source: mcap::McapError,
    },
    /// The file holds no `x-ident-samples` channel.
    #[error("{}: no channel with message_encoding \"x-ident-samples\" and schema_id 0; found {}", file.display(), if found.is_empty() { "no channels".to_string() } else { found.iter().map(|(t, e)| format!("`{t}` ({e})")).collect::<Vec<_>>().join(", ") })]
    NoSampleChannels {
        /// The file.
        file: PathBuf,
        /// The (topic, message encoding) pairs found.
        found: Vec<(String, String)>,
    },
    /// A group's channel metadata is missing a key or holds a bad value.
    #[error("{}: topic `{topic}`: metadata `{key}`: {message}", file.display())]
    BadMetadata {
        /// The file.
        file: PathBuf,
        /// The MCAP topic of the group.
        topic: String,
        /// The metadata key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The `dtype` metadata names no supported sample type.
    #[error("{}: topic `{topic}`: unknown dtype `{got}` (expected f64le, f32le, i32le or i16le)", file.display())]
    UnknownDtype {
        /// The file.
        file: PathBuf,
        /// The MCAP topic of the group.
        topic: String,
        /// The dtype found.
        got: String,
    },
    /// A message's byte length disagrees with its header.
    #[error("{}: topic `{topic}`: block at sample index {sample_index}: {got} bytes, expected {expected} (16-byte header + n_samples × n_channels × dtype size)", file.display())]
    BlockLength {
        /// The file.
        file: PathBuf,
        /// The MCAP topic.
        topic: String,
        /// The block's first sample index (0 when the header itself is cut).
        sample_index: u64,
        /// The byte length the header implies.
        expected: usize,
        /// The byte length of the message.
        got: usize,
    },
    /// A block header's channel count disagrees with the group metadata.
    #[error("{}: topic `{topic}`: block at sample index {sample_index}: n_channels = {got}, metadata lists {expected}", file.display())]
    BlockChannels {
        /// The file.
        file: PathBuf,
        /// The MCAP topic.
        topic: String,
        /// The block's first sample index.
        sample_index: u64,
        /// The channel count from the metadata.
        expected: u32,
        /// The channel count from the block header.
        got: u32,
    },
    /// Samples are missing between two blocks.
    #[error("{}: topic `{topic}`: gap in sample index: expected {expected}, found {found} ({} samples dropped; set allow_gaps to accept)", file.display(), found - expected)]
    SampleGap {
        /// The file.
        file: PathBuf,
        /// The MCAP topic.
        topic: String,
        /// The next index after the previous block.
        expected: u64,
        /// The first index of the block read.
        found: u64,
    },
    /// A block repeats samples already read.
    #[error("{}: topic `{topic}`: overlap in sample index: expected {expected}, found {found}", file.display())]
    SampleOverlap {
        /// The file.
        file: PathBuf,
        /// The MCAP topic.
        topic: String,
        /// The next index after the previous block.
        expected: u64,
        /// The first index of the block read.
        found: u64,
    },
    /// Two groups have different sample rates.
    #[error("{}: topic `{topic}` has sample_rate_hz = {got}, but topic `{first_topic}` has {expected}; groups must share the sample rate", file.display())]
    MismatchedRates {
        /// The file.
        file: PathBuf,
        /// The first group's topic.
        first_topic: String,
        /// The first group's rate.
        expected: f64,
        /// The disagreeing group's topic.
        topic: String,
        /// Its rate.
        got: f64,
    },
    /// Two groups start at different sample indices.
    #[error("{}: topic `{topic}` starts at sample index {got}, but topic `{first_topic}` starts at {expected}; groups must share the start index", file.display())]
    MismatchedStart {
        /// The file.
        file: PathBuf,
        /// The first group's topic.
        first_topic: String,
        /// The first group's start index.
        expected: u64,
        /// The disagreeing group's topic.
        topic: String,
        /// Its start index.
        got: u64,
    },
    /// One group ends (or holds no blocks) while another continues.
    #[error("{}: topic `{topic}` ends at sample index {end}, but topic `{other_topic}` continues at {other_index}; groups must cover the same samples", file.display())]
    GroupEnded {
        /// The file.
        file: PathBuf,
        /// The group that ended.
        topic: String,
        /// The index after its last sample.
        end: u64,
        /// A group that continues.
        other_topic: String,
        /// Where that group continues.
        other_index: u64,
    },
    /// The same channel name appears in two groups (or twice in one).
    #[error("{}: channel `{channel}` appears in topic `{first_topic}` and again in topic `{topic}`", file.display())]
    DuplicateChannel {
        /// The file.
        file: PathBuf,
        /// The repeated channel.
        channel: String,
        /// Where it first appears.
        first_topic: String,
        /// Where it appears again.
        topic: String,
    },
    /// A NaN or infinite sample.
    #[error("{}: channel `{channel}`: non-finite value {value} at sample index {sample_index}", file.display())]
    NonFinite {
        /// The file.
        file: PathBuf,
        /// The channel.
        channel: String,
        /// The sample index.
        sample_index: u64,
        /// The value (NaN, inf or -inf).
        value: f64,
    },
    /// A channel the manifest requires is absent from the recording.
    #[error("{}: channel `{channel}` required by the manifest is absent; the recording has {}", file.display(), quote_list(present))]
    MissingChannel {
        /// The file.
        file: PathBuf,
        /// The missing channel.
        channel: String,
        /// The channels the recording does hold.
        present: Vec<String>,
    },
    /// The recording holds no samples at all.
    #[error("{}: empty recording: no samples", file.display())]
    Empty {
        /// The file.
        file: PathBuf,
    },
    /// A `time_s` column that is not uniform.
    #[error("{}: row {row}: time_s step {got} s differs from the first step {expected} s (relative tolerance {tolerance:e}); give sample_rate_hz and drop time_s, or resample", file.display())]
    NonUniformTime {
        /// The file.
        file: PathBuf,
        /// The 1-based data row (header not counted) whose time breaks the step.
        row: usize,
        /// The first time step.
        expected: f64,
        /// The step ending at `row`.
        got: f64,
        /// The relative tolerance used.
        tolerance: f64,
    },
    /// A table column that does not hold numbers.
    #[error("{}: column `{column}` is not numeric (type {dtype})", file.display())]
    NonNumericColumn {
        /// The file.
        file: PathBuf,
        /// The column.
        column: String,
        /// The column's type as read.
        dtype: String,
    },
    /// A NaN, infinite or empty cell in a table.
    #[error("{}: row {row}, column `{column}`: {what}", file.display())]
    BadCell {
        /// The file.
        file: PathBuf,
        /// The 1-based data row (header not counted).
        row: usize,
        /// The column.
        column: String,
        /// What is wrong ("NaN", "inf", "missing value").
        what: String,
    },
    /// A table without `time_s` and no sample rate given.
    #[error("{}: no time_s column and no sample rate; set sample_rate_hz on the run", file.display())]
    NoTimebase {
        /// The file.
        file: PathBuf,
    },
    /// The CSV/Parquet parser failed.
    #[error("{}: {message}", file.display())]
    Table {
        /// The file.
        file: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// Invalid arguments given to the writer.
    #[error("{}: cannot write: {message}", file.display())]
    Write {
        /// The file being written.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl Error {
    /// Whether the error comes from the input (a manifest, a recording, a model it defines)
    /// rather than from writing a file or a numerical failure of a valid model.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Model { source, .. } => source.is_bad_input(),
            Error::Write { .. } => false,
            _ => true,
        }
    }
}

/// `a`, `b`, `c` with backquotes.
pub(crate) fn quote_list(items: &[String]) -> String {
    if items.is_empty() {
        return "none".to_string();
    }
    items
        .iter()
        .map(|s| format!("`{s}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Result alias for this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
