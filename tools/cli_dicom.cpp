#include "cli_dicom.hpp"

#include <iterator>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "saddle/printable.hpp"

namespace saddle::cli {

namespace {

std::string range_text(double low, double high) {
  return low == high ? format_number(low) : fmt::format("{} .. {}", format_number(low), format_number(high));
}

}  // namespace

std::string dicom_text(const DicomInfo& dicom) {
  std::string text;
  auto out = std::back_inserter(text);
  fmt::format_to(out, "series:      {} (the volume is the one marked *)\n", dicom.series.size());
  for (const DicomSeries& s : dicom.series) {
    fmt::format_to(out, "  {} {}  {}  {}  {} images, {} x {} x {}{}\n", s.uid == dicom.chosen_uid ? '*' : ' ',
                   s.uid.empty() ? "(no SeriesInstanceUID)" : printable(s.uid),
                   s.modality.empty() ? "-" : printable(s.modality),
                   s.description.empty() ? "-" : "\"" + printable(s.description) + "\"", s.images, s.dims[0],
                   s.dims[1], s.dims[2], s.files != s.images ? fmt::format(" in {} file{}", s.files, s.files == 1 ? "" : "s") : std::string());
  }
  if (dicom.rescaled) {
    fmt::format_to(out, "rescale:     value = {} * stored + {} (stored {}, applied)\n",
                   range_text(dicom.slope_min, dicom.slope_max),
                   range_text(dicom.intercept_min, dicom.intercept_max), dicom.stored_type);
  } else {
    fmt::format_to(out, "rescale:     none (slope 1, intercept 0: the stored {} values)\n", dicom.stored_type);
  }
  return text;
}

nlohmann::ordered_json dicom_json(const DicomInfo& dicom) {
  nlohmann::ordered_json series = nlohmann::ordered_json::array();
  for (const DicomSeries& s : dicom.series) {
    series.push_back({{"uid", s.uid},
                      {"modality", s.modality},
                      {"description", s.description},
                      {"images", s.images},
                      {"files", s.files},
                      {"dims", s.dims}});
  }
  return {
      {"series", series},
      {"chosen", dicom.chosen_uid},
      {"stored_type", dicom.stored_type},
      {"rescale",
       {{"applied", dicom.rescaled},
        {"slope", {dicom.slope_min, dicom.slope_max}},
        {"intercept", {dicom.intercept_min, dicom.intercept_max}}}},
      {"tilted", dicom.tilted},
  };
}

}  // namespace saddle::cli
