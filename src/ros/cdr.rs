//! The bytes ros2-client puts on the wire for a message, and back.
//!
//! ros2-client 0.12 publishes through RustDDS's `no_key::DataWriterCdr<M>`, i.e.
//! `CDRSerializerAdapter<M, LittleEndian>` (which calls `cdr_encoding::to_writer`), and RustDDS
//! wraps the result in a `SerializedPayload` with the representation identifier `CDR_LE`
//! (`00 01`) and zero representation options (`00 00`). [`to_wire`] builds exactly that, from
//! the same RustDDS items, so a test of its output is a test of what goes on the wire.

use ros2_client::dds::rustdds::{
    no_key::SerializerAdapter,
    serialization::{deserialize_from_cdr_with_rep_id, CDRSerializerAdapter},
    RepresentationIdentifier,
};
use serde::{de::DeserializeOwned, Serialize};

/// A message could not be encoded or decoded.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// The CDR encoder or decoder failed.
    #[error("CDR: {0}")]
    Cdr(String),
    /// The bytes are too short to hold the 4-byte encapsulation header.
    #[error("CDR payload of {0} bytes has no encapsulation header")]
    NoHeader(usize),
    /// The decoder stopped before the end of the bytes.
    #[error("CDR payload has {0} bytes left over after the message")]
    TrailingBytes(usize),
}

/// The serialized payload of `msg` as ros2-client sends it: 4-byte encapsulation header
/// (`00 01 00 00`, CDR little endian) followed by the CDR body.
pub fn to_wire<M: Serialize>(msg: &M) -> Result<Vec<u8>, CdrError> {
    let body = <CDRSerializerAdapter<M> as SerializerAdapter<M>>::to_bytes(msg)
        .map_err(|e| CdrError::Cdr(e.to_string()))?;
    let rep_id = <CDRSerializerAdapter<M> as SerializerAdapter<M>>::output_encoding();
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&rep_id.to_bytes());
    out.extend_from_slice(&[0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Decodes a serialized payload (encapsulation header + CDR body, either byte order) as RustDDS
/// does on reception. Trailing bytes beyond a 4-byte alignment pad are an error.
pub fn from_wire<M: DeserializeOwned>(bytes: &[u8]) -> Result<M, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::NoHeader(bytes.len()));
    }
    let rep_id = RepresentationIdentifier::from_bytes(&bytes[0..2])
        .map_err(|e| CdrError::Cdr(e.to_string()))?;
    let body = &bytes[4..];
    let (msg, used) = deserialize_from_cdr_with_rep_id::<M>(body, rep_id)
        .map_err(|e| CdrError::Cdr(e.to_string()))?;
    let left = body.len().saturating_sub(used);
    if left >= 4 {
        return Err(CdrError::TrailingBytes(left));
    }
    Ok(msg)
}
