cmake_minimum_required(VERSION 3.16)
project(exo_config NONE)
find_package(ament_cmake REQUIRED)
install(DIRECTORY launch params urdf eds DESTINATION share/${PROJECT_NAME})
# synthesized admittance-shaping gains (written by admittance_synthesize), found by launch files via find-pkg-share
file(GLOB ADMITTANCE_GAINS ${CMAKE_CURRENT_SOURCE_DIR}/admittance_gains*.yaml)
install(FILES ${ADMITTANCE_GAINS} DESTINATION share/${PROJECT_NAME})
ament_package()
