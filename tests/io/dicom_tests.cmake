# The DICOM reader: real files of tests/data/dicom and series the tests write with GDCM.
saddle_add_test(test_volume_dicom ${CMAKE_CURRENT_LIST_DIR}/test_volume_dicom.cpp)
target_link_libraries(test_volume_dicom PRIVATE gdcmMSFF)
