// saddle info — the DICOM part of the report: the series found and the rescale applied.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "saddle/io.hpp"

namespace saddle::cli {

// "series:" and "rescale:" lines of the text report.
std::string dicom_text(const DicomInfo& dicom);
// {"series": [...], "chosen": UID, "stored_type": ..., "rescale": {...}, "tilted": ...}
nlohmann::ordered_json dicom_json(const DicomInfo& dicom);

}  // namespace saddle::cli
