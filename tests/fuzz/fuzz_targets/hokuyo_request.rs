//! A SCIP 2.0 request line, as the emulated laser reads it (rpl_runtime::hokuyo::Request::parse): a request
//! that parses is written (Request::to_bytes, with its terminator) and parsed back to itself.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rpl_runtime::hokuyo::Request;

fuzz_target!(|data: &[u8]| {
    if let Ok(request) = Request::parse(data) {
        let bytes = request.to_bytes();
        let line = bytes.strip_suffix(b"\n").expect("a request line ends with LF");
        assert_eq!(
            Request::parse(line).as_ref(),
            Ok(&request),
            "{request:?} written as {bytes:?}"
        );
    }
});
