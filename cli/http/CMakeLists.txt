# crdbrd::http — what the station's and the editor's HTTP servers share, without Beast: the checks
# of a request's header (Host, cross-site requests, tokens), the embedded pages' file table and
# RequestError, what both APIs throw for a request they refuse.
crdbrd_library(http src/request_checks.cpp)
