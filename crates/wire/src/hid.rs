//! 64-byte HID reports carrying the byte stream, SPEC §5.3: `n (1..=63) | n stream bytes | zero
//! padding to 64`. Reports concatenate into the COBS stream; frames may span reports.

use crate::{Error, HID_REPORT_LEN};

/// Most stream bytes in one report.
pub const HID_PAYLOAD_MAX: usize = HID_REPORT_LEN - 1;

/// Split stream bytes into reports; `on_report` is called once per 64-byte report (an empty
/// `stream` gives no report).
pub fn wrap(stream: &[u8], mut on_report: impl FnMut(&[u8; HID_REPORT_LEN])) {
    for part in stream.chunks(HID_PAYLOAD_MAX) {
        let mut r = [0u8; HID_REPORT_LEN];
        r[0] = part.len() as u8;
        if let Some(dst) = r.get_mut(1..1 + part.len()) {
            dst.copy_from_slice(part);
        }
        on_report(&r);
    }
}

/// Number of reports [`wrap`] makes for `n` stream bytes.
pub const fn report_count(n: usize) -> usize {
    n.div_ceil(HID_PAYLOAD_MAX)
}

/// The stream bytes carried by one report (without report ID). `HidReport` if `n` is 0 or > 63
/// or the report is shorter than `1 + n`. Padding is not checked.
pub fn unwrap(report: &[u8]) -> Result<&[u8], Error> {
    let n = *report.first().ok_or(Error::HidReport)? as usize;
    if n == 0 || n > HID_PAYLOAD_MAX {
        return Err(Error::HidReport);
    }
    report.get(1..1 + n).ok_or(Error::HidReport)
}
