# libFuzzer targets, one per reader of user files (docs/RELIABILITY.md, scripts/fuzz.sh), built
# with -DFORM2FIT_FUZZ=ON by clang. Each target's name is READER_fuzz; its regression inputs (every
# finding, fixed) are fuzz/regressions/READER/, replayed by the ctest `fuzz_regressions_READER`.
add_library(form2fit_fuzz_files STATIC fuzz_files.cc)
target_link_libraries(form2fit_fuzz_files PUBLIC form2fit_common)

set(fuzz_readers kit mesh frame plan dataset model)
set(kit_fuzz_deps form2fit_kits)
set(mesh_fuzz_deps form2fit_kits)
set(frame_fuzz_deps form2fit_perception)
set(plan_fuzz_deps form2fit_planning)
set(dataset_fuzz_deps form2fit_data form2fit_nn)
set(model_fuzz_deps form2fit_nn)
foreach(r ${fuzz_readers})
  add_executable(${r}_fuzz ${r}_fuzz.cc)
  target_link_libraries(${r}_fuzz PRIVATE form2fit_fuzz_files ${${r}_fuzz_deps})
  target_link_options(${r}_fuzz PRIVATE -fsanitize=fuzzer)
  # Every input that once crashed it, run once each (libFuzzer runs the files it is given).
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${r})
    add_test(NAME fuzz_regressions_${r}
             COMMAND ${CMAKE_SOURCE_DIR}/scripts/fuzz.sh --replay ${r} --build ${CMAKE_BINARY_DIR})
    set_tests_properties(fuzz_regressions_${r} PROPERTIES LABELS "fuzz")
  endif()
endforeach()

# Seeds from the tool's own files (scripts/fuzz.sh): packed folders, the plan target's model.
add_executable(form2fit_fuzz_pack fuzz_pack.cc)
target_link_libraries(form2fit_fuzz_pack PRIVATE form2fit_fuzz_files form2fit_nn form2fit_perception)
