//! The crate's one error type.

/// Errors of the `dsp` crate. Every variant carries the facts needed to fix the call: the
/// parameter or channel, what was expected and what was given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration parameter is out of range.
    ///
    /// Displays as e.g. "overlap (8192 samples) must be less than segment_len (8192)".
    #[error("{parameter} ({got}) must be {expected}")]
    InvalidParameter {
        /// The parameter's name, as spelled in the config struct (e.g. `overlap`).
        parameter: &'static str,
        /// What the value must be.
        expected: String,
        /// The value given, with its unit.
        got: String,
    },
    /// The wrong number of channels was passed.
    #[error("expected {expected} channels (input first, then the outputs), got {got}")]
    ChannelCount {
        /// Number of channels expected.
        expected: usize,
        /// Number of channels given.
        got: usize,
    },
    /// A channel's slice does not have the length of the input channel (channel 0).
    #[error("channel {channel} has {got} samples, expected {expected} (the length of channel 0)")]
    ChannelLength {
        /// Channel index (0 = input).
        channel: usize,
        /// Expected number of samples.
        expected: usize,
        /// Number of samples given.
        got: usize,
    },
    /// A buffer passed to a `*_with_scratch` call has the wrong length.
    #[error("buffer `{buffer}` has length {got}, expected {expected}")]
    BufferLength {
        /// Name of the argument.
        buffer: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// The record is too short for the requested analysis.
    #[error("{what} needs at least {needed} samples, got {got}")]
    TooShort {
        /// What needed the samples (e.g. "one Welch segment").
        what: &'static str,
        /// Samples needed.
        needed: usize,
        /// Samples available.
        got: usize,
    },
    /// An output index is out of range.
    #[error("output {index} does not exist: the estimate has {n_outputs} outputs")]
    NoSuchOutput {
        /// Requested output index.
        index: usize,
        /// Number of outputs.
        n_outputs: usize,
    },
    /// No periodicity was found in the input.
    #[error(
        "no period found between {min_samples} and {max_samples} samples \
         (best normalised autocorrelation {best_correlation:.3}, need at least {threshold:.3})"
    )]
    PeriodNotFound {
        /// Smallest lag searched.
        min_samples: usize,
        /// Largest lag searched.
        max_samples: usize,
        /// Best normalised autocorrelation found.
        best_correlation: f64,
        /// Required normalised autocorrelation.
        threshold: f64,
    },
    /// A band estimate handed to `stitch` is malformed.
    #[error("band {band} (`{name}`): {problem}")]
    InvalidBand {
        /// Index of the band in the slice.
        band: usize,
        /// Its name.
        name: String,
        /// What is wrong.
        problem: String,
    },
}

impl Error {
    /// Checks that every output of `ys` has the input `x`'s length ([`Error::ChannelLength`],
    /// channel 1 the first output).
    pub(crate) fn check_outputs(x: &[f64], ys: &[&[f64]]) -> Result<(), Error> {
        for (i, y) in ys.iter().enumerate() {
            if y.len() != x.len() {
                return Err(Error::ChannelLength {
                    channel: i + 1,
                    expected: x.len(),
                    got: y.len(),
                });
            }
        }
        Ok(())
    }

    /// Whether the error comes from the input (a configuration, a record too short, no period)
    /// rather than from a malformed call (buffers or channels of the wrong size).
    pub fn is_bad_input(&self) -> bool {
        !matches!(
            self,
            Error::ChannelCount { .. }
                | Error::ChannelLength { .. }
                | Error::BufferLength { .. }
                | Error::NoSuchOutput { .. }
        )
    }

    pub(crate) fn invalid(
        parameter: &'static str,
        expected: impl Into<String>,
        got: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            parameter,
            expected: expected.into(),
            got: got.into(),
        }
    }
}
