// The report page's template and script, embedded at build time by web/build.mjs (internal).
#pragma once

namespace swarmpc::internal {

/// report.html with the placeholders {{TITLE}}, {{DATA}} and {{SCRIPT}}.
extern const char* const kReportTemplate;
/// The bundled (minified) replay script: three.js and web/src/*.js.
extern const char* const kReportScript;

}  // namespace swarmpc::internal
