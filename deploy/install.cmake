# `cmake --install BUILD [--prefix P]` (default prefix /usr/local): the gripfarm binary, the
# bundled scenarios, the systemd units (their binary and documentation paths set to the prefix),
# the env file templates, the SLURM script, the docs and the runtime package list.
#   P/bin/gripfarm
#   P/share/gripfarm/scenarios/*.json
#   P/share/gripfarm/slurm/gripfarm.sbatch           (finds ../../../bin/gripfarm)
#   P/share/gripfarm/systemd/{worker,coordinator}.env (templates for /etc/gripfarm)
#   P/share/gripfarm/systemd/lab-network.conf        (the drop-in for public-address labs)
#   P/share/gripfarm/nftables/gripfarm-coordinator.nft (the coordinator port's firewall rules)
#   P/lib/systemd/system/gripfarm-{worker,coordinator}@.service
#   P/share/doc/gripfarm/{README.md,docs/*.md,deploy/README.md,runtime-packages.txt}
# deploy/install.sh runs this and also sets up /etc/gripfarm and the uninstaller
# (P/share/gripfarm/uninstall.sh, installed-files.txt).
set(CMAKE_INSTALL_DOCDIR share/doc/gripfarm)  # not share/doc/GripFarm
include(GNUInstallDirs)
set(GRIPFARM_DEPLOY ${PROJECT_SOURCE_DIR}/deploy)
install(TARGETS gripfarm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/gripfarm/scenarios
        FILES_MATCHING PATTERN "*.json")
install(PROGRAMS ${GRIPFARM_DEPLOY}/slurm/gripfarm.sbatch DESTINATION ${CMAKE_INSTALL_DATADIR}/gripfarm/slurm)
install(FILES ${GRIPFARM_DEPLOY}/systemd/worker.env ${GRIPFARM_DEPLOY}/systemd/coordinator.env
        ${GRIPFARM_DEPLOY}/systemd/lab-network.conf DESTINATION ${CMAKE_INSTALL_DATADIR}/gripfarm/systemd)
install(FILES ${GRIPFARM_DEPLOY}/nftables/gripfarm-coordinator.nft
        DESTINATION ${CMAKE_INSTALL_DATADIR}/gripfarm/nftables)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${GRIPFARM_DEPLOY}/runtime-packages.txt
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
file(GLOB GRIPFARM_DOCS ${PROJECT_SOURCE_DIR}/docs/*.md)
install(FILES ${GRIPFARM_DOCS} DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)
install(FILES ${GRIPFARM_DEPLOY}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR}/deploy)
# The units name /usr/local; the prefix is known only at install time (--prefix).
foreach(unit gripfarm-worker@.service gripfarm-coordinator@.service)
  install(CODE "
    set(prefix \"\${CMAKE_INSTALL_PREFIX}\")
    file(READ \"${GRIPFARM_DEPLOY}/systemd/${unit}\" text)
    string(REPLACE \"/usr/local/bin/gripfarm\" \"\${prefix}/${CMAKE_INSTALL_BINDIR}/gripfarm\" text \"\${text}\")
    string(REPLACE \"/usr/local/share/gripfarm\" \"\${prefix}/${CMAKE_INSTALL_DATADIR}/gripfarm\" text \"\${text}\")
    string(REPLACE \"/usr/local/share/doc/gripfarm\" \"\${prefix}/${CMAKE_INSTALL_DOCDIR}\" text \"\${text}\")
    set(dest \"\$ENV{DESTDIR}\${prefix}/lib/systemd/system\")
    file(MAKE_DIRECTORY \"\${dest}\")
    file(WRITE \"\${dest}/${unit}\" \"\${text}\")
    message(STATUS \"Installing: \${dest}/${unit}\")
  ")
endforeach()
